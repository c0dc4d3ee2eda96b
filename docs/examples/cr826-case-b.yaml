# NASA CR-826 (Greensite 1967), case B of Sec. 3.3.2.1 (p. 66): t = 152 s, rate
# gyro at SN966, lag(s) tau = 0.0265 s, the first bending mode alone
# ("only one bending mode at a time was considered", p. 67); root locus: Fig. 30.
name: CR-826 case B
source: "A. L. Greensite, NASA CR-826 (1967), Eq. (106), case B, Fig. 30"
kind: databook
units: US
conventions:      # CR-826's, mapped onto lvstab's on reading (docs/vehicle-format.md)
  delta: nose_up        # Eq. (88): I theta'' = T_c l_c delta + L_alpha l_alpha theta
  mode_force: minus     # Eq. (87): (s^2 + 2 zeta omega s + omega^2) q = -(T_c / M) delta
  slope: rotation       # Eq. (89): the gyro reads theta + sigma q
flight_points:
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
control:          # Eq. (106): K_A (s + K_I)/s (K_R s + 1) K_c/(s + K_c) 1/(0.0265 s + 1)
  attitude_sensor: SN966
  rate_gyro: SN966
  gains: {K_p: 1.0, K_d: 0.333}   # K_A (1 + K_R s): K_R = 0.333 s; gain_scale is K_A
  gain_scale: 1.8                  # the footnote's K_A (p. 67)
  integral: 0.40                   # K_I, 1/s
  actuator: {order: 1, omega: 30.0}  # K_c = 30 1/s
  filters:
    - {type: lag, tau: 0.0265}
