# NASA CR-826 (Greensite 1967), Appendix A: the "typical launch vehicle" at 0.5, 72 and
# 152 s (A.1 rigid body p. 97, A.3 bending p. 98; printed page numbers), with the loop of
# its Eq. (106) as in case A (rate and position gyro at SN966, one lag of 0.0265 s).
# mu_alpha and mu_c as A.1 tabulates them (at 152 s its L_alpha l_alpha / I_yy gives
# 0.112, not the 0.19 it prints: the printed value is the one Fig. 30 uses).
name: CR-826 Appendix A, case A loop
source: "A. L. Greensite, NASA CR-826 (1967), Appendix A, Eq. (106)"
kind: databook
units: US
conventions:      # CR-826's, mapped onto lvstab's on reading (docs/vehicle-format.md)
  delta: nose_up        # Eq. (88): I theta'' = T_c l_c delta + L_alpha l_alpha theta
  mode_force: minus     # Eq. (87): (s^2 + 2 zeta omega s + omega^2) q = -(T_c / M) delta
  slope: rotation       # Eq. (89): the gyro reads theta + sigma q
flight_points:
  - time: 0.5
    mu_alpha: 0.0
    mu_c: 3.21
    thrust: 308000       # T_c, lb
    modes:
      - frequency: 16.5      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 2540   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: 0.0384, SN966: -0.0702, SN1212: -0.055}   # rad/ft
      - frequency: 41.6      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 2470   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: 0.00192, SN966: 0.1037, SN1212: -0.1218}   # rad/ft
      - frequency: 67.4      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 4400   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: -0.077, SN966: -0.3281, SN1212: -0.272}   # rad/ft
  - time: 72
    mu_alpha: 2.8
    mu_c: 4.56
    thrust: 342000       # T_c, lb
    modes:
      - frequency: 18.9      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 1590   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: 0.0044, SN966: -0.0543, SN1212: -0.0648}   # rad/ft
      - frequency: 60.7      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 9550   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: -0.0276, SN966: 0.5672, SN1212: -0.171}   # rad/ft
      - frequency: 87.1      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 1840   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: -0.0813, SN966: -0.0951, SN1212: 0.565}   # rad/ft
  - time: 152
    mu_alpha: 0.19
    mu_c: 11.1
    thrust: 356000       # T_c, lb
    modes:
      - frequency: 41.1      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 1200   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: 0.0623, SN966: -0.1475, SN1212: -0.1375}   # rad/ft
      - frequency: 72.9      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 2260   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: 0.0309, SN966: 0.2182, SN1212: -0.368}   # rad/ft
      - frequency: 238.0      # rad/s
        damping: 0.0         # Sec. 3.3.1.4 (p. 56): "we assume that the mode damping is zero"
        generalised_mass: 1420   # slug
        gimbal_displacement: 1.0   # p. 50: normalised to unity at the engine swivel
        slopes: {SN400: -0.2902, SN966: -0.029, SN1212: 0.34}   # rad/ft
control:          # Eq. (106): K_A (s + K_I)/s (K_R s + 1) K_c/(s + K_c) 1/(0.0265 s + 1)
  attitude_sensor: SN966
  rate_gyro: SN966
  gains: {K_p: 1.0, K_d: 0.333}   # K_A (1 + K_R s): K_R = 0.333 s; gain_scale is K_A
  gain_scale: 1.8                  # the footnote's K_A (p. 67)
  integral: 0.40                   # K_I, 1/s
  actuator: {order: 1, omega: 30.0}  # K_c = 30 1/s
  filters:
    - {type: lag, tau: 0.0265}
