# NASA CR-826 (Greensite 1967), Table 1 (p. 14): a typical vehicle at maximum dynamic
# pressure, rigid, with the loop of Fig. 10 (p. 34): K_A (K_R s + 1) and the actuator
# K_c / (s + K_c), K_c = 15 1/s (Eq. 64, p. 40). mu_alpha and mu_c as Table 1 prints them
# (what Eq. 64 substitutes); its physical quantities (I = 2.43e6 slug ft^2, L_alpha =
# 240,000 lb/rad, l_alpha = 38.0 ft, T_c = 341,000 lb, l_c = 32.3 ft) give 3.753 and 4.533.
name: CR-826 Table 1
source: "A. L. Greensite, NASA CR-826 (1967), Table 1, Fig. 10, Eq. (64)"
kind: databook
units: US
conventions: {delta: nose_up}     # Eq. (88): I theta'' = T_c l_c delta + L_alpha l_alpha theta
flight_points:
  - mach: 1.3           # V = 1320 ft/s at maximum dynamic pressure (the table gives no Mach)
    mu_alpha: 3.75      # 1/s^2
    mu_c: 4.54          # 1/s^2
control:
  attitude_sensor: gyro
  rate_gyro: gyro
  gains: {K_p: 1.0, K_d: 0.4}    # K_A (K_R s + 1), K_R = 0.4 s; gain_scale is K_A
  gain_scale: 2.0                # K_A
  actuator: {order: 1, omega: 15.0}
