# The paper's two-stage vehicle (Trikha et al., Table 2, section 5.1) with the
# assumptions of the project's spec, section 7. Total length 40 m, 56 elements.
# mass_per_length of the nose segments follows the equal-wall rule
# 546 * sqrt((I2/A) / 0.9744) kg/m (a test checks these numbers against it);
# radius defaults to the thin-walled sqrt(2 I2/A).
name: two-stage vehicle of Trikha et al. (Table 2)
assumptions:
  - "segment lengths are fractions of l = 40 m (section 5.1); 56 elements"
  - "stage segments: rhoA = 546 kg/m, EI = rhoA (E/rho)(I2/A) = 1.364e10 N m^2"
  - "thin-walled shells of equal wall: r = sqrt(2 I2/A); nose rhoA = 546 sqrt((I2/A)/0.9744)"
  - "rhoI = rhoA I2/A for every segment, falling with rhoA as propellant burns"
  - "aerodynamic radius linear from 0 at the tip through the element-centre radii; S_ref of the stage (r = 1.396 m)"
  - "cone half angle atan(r_payload / 0.06 l), about 34 degrees"
  - "stage 1 (the tail segment) is the solid motor: 85 % of its mass is propellant, burning uniformly"
  - "motor: p_c = 7 MPa, T_c = 3300 K, gamma = 1.18, 26 kg/kmol, eps = 8; throat sized for 5140 kN at sea level; port area 0.5 m^2"
  - "structural damping: 5 % of the strain energy dissipated per cycle, stiffness-proportional at omega_1"
  - "gravity off (eq 59); Mach number on the sea-level speed of sound"
  - "model form paper: the spec's equations as written (thrust follower at the tail, the paper's velocity-induced terms, C_rho)"
p: 3
segments:
  - {name: nose cone tip, length: 0.4, elements: 1, E_over_rho: 2.5e7, I2_over_A: 0.0625, mass_per_length: 138.281478302}
  - {name: nose cone 2, length: 0.4, elements: 1, E_over_rho: 2.5e7, I2_over_A: 0.1875, mass_per_length: 239.510546165}
  - {name: nose cone 3, length: 0.8, elements: 1, E_over_rho: 2.5e7, I2_over_A: 0.4202, mass_per_length: 358.551900730}
  - {name: nose cone 4, length: 0.8, elements: 1, E_over_rho: 2.5e7, I2_over_A: 0.8008, mass_per_length: 494.978160438}
  - {name: payload bay, length: 1.6, elements: 2, E_over_rho: 2.5e7, I2_over_A: 1.3039, mass_per_length: 631.605855654}
  - {name: stage 2, length: 18.0, elements: 25, E_over_rho: 2.564e7, I2_over_A: 0.9744, mass_per_length: 546.0}
  - {name: stage 1, length: 18.0, elements: 25, E_over_rho: 2.564e7, I2_over_A: 0.9744, mass_per_length: 546.0, propellant_fraction: 0.85}
nose:
  cone_length: 2.4           # 0.06 l; half angle atan(r_payload / cone_length), about 34 deg
aerodynamics:
  reference_radius: 1.396    # S_ref = pi r^2, the stage cross-section
motor:
  burning_segments: [stage 1]
  chamber_pressure: 7.0e6    # Pa
  chamber_temperature: 3300  # K
  gamma: 1.18
  molar_mass: 26.0           # kg/kmol
  area_ratio: 8.0
  target_thrust: 5.14e6      # N at sea level and chamber_pressure: sizes the throat
  port_area: 0.5             # m^2, combustion chamber port (p_c A_c in the axial force)
damping:
  energy_loss_per_cycle: 0.05  # zeta = 0.05 / (4 pi), stiffness-proportional at omega_1
flight:
  gravity: false             # eq 59; true: vertical ascent
  mach_reference: sea_level  # M = c / c_0 (the paper); or local
model: paper                 # the model form (docs/model.md): paper | consistent-loads | body-frame
