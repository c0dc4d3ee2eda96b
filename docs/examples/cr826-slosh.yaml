# NASA CR-826 (Greensite 1967): the typical vehicle at 72 s (Appendix A.1, p. 97) with its
# two slosh pendulums (A.2, p. 97) and the rigid loop of Fig. 10 (K_A (K_R s + 1) through
# K_c / (s + K_c); K_A = 2, K_R = 0.4 s, K_c = 15 1/s as in Table 1), the slosh equations of
# Sec. 3.3.1.2 (Eqs. 74-76, alpha = theta). No bending mode: "the rigid-body and slosh modes
# can also be examined independently of the bending modes" (p. 55).
name: CR-826 72 s with slosh
source: "A. L. Greensite, NASA CR-826 (1967), Appendix A.1-A.2, Eqs. (74)-(82), Fig. 10"
kind: databook
units: US
conventions: {delta: nose_up}
flight_points:
  - time: 72
    inertia: 2.42e+6            # I_yy, slug ft^2
    thrust: 342000              # T_c, lb
    arm_control: 32.3           # l_c, ft
    normal_force_slope: 198000  # L_alpha, lb/rad
    arm_alpha: 34.1             # l_alpha, ft
    mass: 5058                  # m_0, slug
    axial_acceleration: 66.3    # U0_dot, ft/s^2
    slosh:                      # A.2: m_P, L_P, l_P (hinge forward of the centre of mass)
      - {mass: 388, length: 2.73, hinge: 5.56}
      - {mass: 280, length: 2.75, hinge: -20.62}
control:
  attitude_sensor: gyro
  rate_gyro: gyro
  gains: {K_p: 1.0, K_d: 0.4}
  gain_scale: 2.0
  actuator: {order: 1, omega: 15.0}
