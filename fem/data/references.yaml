# Reference answers of the validation suite (spec section 8), with where they come from
# and how precisely the source states them. `tolerance` is relative and is set by the
# reference's own precision, never by what the code computes.
free_free:
  source: "roots of cos(b) cosh(b) = 1, lambda*_n = b_n^2 (exact, 13 digits)"
  values: [22.37328544806, 61.67282286792, 120.90339172712, 199.85944812720]
  tolerance: 1.0e-6
table1:
  source: "Trikha et al., Table 1, 'Present work' row (50 Hermite elements); the paper's two sources differ by up to 1.3e-3"
  q_over_pi2: [0.0, 1.0, 2.0, 5.0]
  first: [22.373, 20.992, 19.565, 15.114]
  second: [61.673, 59.791, 57.826, 51.261]
  tolerance: 1.0e-3
coalescence:
  source: "Trikha et al., section 5.1: first two bending modes coalesce at Q/pi^2 = 11.11 (4 digits)"
  q_over_pi2: 11.11
  tolerance: 5.0e-4
beck:
  source: "Beck's column, clamped-free, tip follower force: P l^2 / EI = 20.05 (4 digits)"
  value: 20.05
  tolerance: 2.5e-4
moving_beam:
  source: "axially moving pinned-pinned beam without tension: divergence at c (rhoA l^2/EI)^(1/2) = pi"
  value: 3.141592653589793
  tolerance: 1.0e-5
euler:
  source: "Euler buckling, pinned-pinned, conservative end load: P l^2 / EI = pi^2"
  value: 9.869604401089358
  tolerance: 1.0e-5
h_convergence:
  source: "Hermite cubic eigenvalue error falls as h^4"
  rate: 4.0
  tolerance: 0.1
rigid_consistent:
  source: "consistent follower loads are in equilibrium with P(x) for a rigid rotation: the four rigid-body eigenvalues stay at zero up to the round-off scatter of their nilpotent block (spec section 4: O(1e-2..1e-1)); solved in the first 24 stationary modes, which hold the rigid-body modes exactly and keep the scatter at 0.013 (the full model's highest modes raise it to 0.037)"
  bound: 0.05
  modes: 24
rigid_paper:
  source: "the review's measurement of the paper's loads at lift-off: rigid pitch pair near +-4.6i rad/s (2 digits)"
  value: 4.6
  tolerance: 1.1e-2
rigid_limit:
  source: "rigid-body limit of the paper's loads: the follower p_c A_c at the tail instead of l_1 is a couple p_c A_c (l - l_1) theta, restoring: omega^2 = p_c A_c (l - l_1) / J_cg; the elastic coupling falls as 1/EI (2.4 % at EI x 1), so at EI x 1000 it is 2.4e-5"
  stiffness_scale: 1000.0
  tolerance: 1.0e-4
