# What NASA CR-826 (Greensite 1967) prints for its cases, read on the rendered pages
# (pdftoppm at 170 dpi; printed page numbers). Root-locus points: read off the figure
# against its tick marks (about 33 px per unit at 170 dpi: +-0.15/s reading error); a
# figure drawn in 1967 is itself accurate to perhaps half a unit. Used by
# tests/fem/test_cr826.py and scripts/cr826_table.py (docs/validation.md).
table1:                       # Table 1 (p. 14), Eq. (64) (p. 40), Eqs. (65)-(66) (pp. 40-41)
  real_pole: -11.07
  quadratic: [3.93, 7.22]     # s^2 + 3.93 s + 7.22
  a: 1.965
  b: 1.83
  c: -3.75
  peak: -0.648                # theta(t)max of Eq. (65), unit step theta_w
  peak_time: 1.09             # s
  final: -0.52                # theta_ss
  overshoot: 0.25             # "about a 25-percent overshoot"
appendix_A:                   # A.3 (p. 98): A(i) = 1 - T_c sigma(i) / (M(i) mu_c), N.D.
  times: [0.5, 72, 152]
  SN400: [[-0.45, 0.793, -0.665], [0.925, 1.217, 0.562], [2.68, 4.31, 7.55]]
  SN966: [[3.65, 3.56, 4.94], [-3.03, -3.45, -2.10], [8.16, 4.88, 1.65]]
  rigid:                      # A.1 (p. 97): the physical quantities and the printed mu's
    - {time: 0.5, inertia: 3.25e+6, thrust: 308000, arm_control: 33.9, normal_force_slope: 0, arm_alpha: 0, mu_c: 3.21, mu_alpha: 0}
    - {time: 72, inertia: 2.42e+6, thrust: 342000, arm_control: 32.3, normal_force_slope: 198000, arm_alpha: 34.1, mu_c: 4.56, mu_alpha: 2.80}
    - {time: 152, inertia: 1.50e+6, thrust: 356000, arm_control: 46.8, normal_force_slope: 9000, arm_alpha: 18.6, mu_c: 11.10, mu_alpha: 0.19}
cases:                        # Eq. (106), cases A-D (p. 66), Figs. 29-32 (pp. 68-71), p. 67
  a:
    figure: 29
    verdict: stable           # "the mode slope at the gyro location is negative. This implies a stable condition"
    crossings:                # gains the figure labels on the imaginary axis
      - {gain: 0.90, branch: rigid, frequency: 1.25}
      - {gain: 4.4, branch: bending 1, frequency: 26.0}
    points:                   # label: [Re, Im] read off the figure
      rigid: {1.8: [-0.8, 2.1], 3.9: [-2.1, 3.95], 10.9: [-1.3, 7.1]}
      bending 1: {1.4: [-0.85, 21.0], 3.7: [-0.8, 24.8], 4.4: [-0.2, 26.0]}
  b:
    figure: 30
    verdict: unstable         # "the departure angle of the bending pole is into the right-half plane"; "Case B is unsatisfactory"
    crossings: []
    points:
      rigid: {1: [-1.5, 3.6], 2: [-3.9, 6.0], 8: [-2.0, 14.1]}
      bending 1: {1: [0.3, 44.0], 2: [1.1, 46.1], 5: [4.3, 52.1]}
  c:
    figure: 31
    verdict: stable           # "a double lag filter ... to stabilize the bending mode"
    crossings:
      - {gain: 1.0, branch: rigid, frequency: 1.6}
      - {gain: 3.9, branch: bending 1, frequency: 12.8}
    zeros: 20.2               # the bending pair's zeros drawn on the real axis at +-20.2
    phase_margin: 37          # "The phase margin in Fig. 31 is about 37 degrees"
    points:
      rigid: {1: [0.1, 1.6], 3: [-2.5, 4.2], 3.9: [-5.7, 7.4], 5: [-10.3, 13.6]}
      bending 1: {1: [-0.8, 18.0], 3: [-1.6, 15.4], 5: [1.15, 11.8]}
  d:
    figure: 32
    verdict: stable
    crossings:
      - {gain: 3.7, branch: rigid, frequency: 12.0}
    zeros: 50.0               # the bending pair's zeros on the real axis at +-50
    phase_margin: 85          # "in Fig. 32, it is about 85 degrees"
    points:
      rigid: {1: [-1.45, 4.0], 2: [-1.8, 8.0], 3: [-0.7, 10.7], 5: [1.6, 13.9]}
      bending 1: {1: [-1.2, 41.0], 8: [-4.9, 42.3]}
footnote:                     # p. 67, cases C and D: "With K_A = 1.8, the gain margin is on the order of 6 db."
  gain: 1.8
  gain_margin_db: 6
