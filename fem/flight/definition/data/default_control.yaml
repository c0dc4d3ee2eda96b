# The built-in `default-controlled` vehicle: the default vehicle (default_vehicle.yaml)
# with these keys written over it. docs/control.md says how the loop was designed.
name: two-stage vehicle of Trikha et al. (Table 2) with its attitude loop
assumptions:
  - "model form body-frame: the paper's velocity-induced terms put -m c^2 on a rigid rotation (a pitch divergence at 87 rad/s at Mach 2.5, above the first bending mode) that no attitude loop below the bending modes can hold; the classical body-frame model is the one flight-control design works with"
  - "attitude loop: engine gimbal at the tail, second-order actuator 50 rad/s, damping 0.7; attitude sensor at 20 m (near the first bending mode's slope node, 20.3 m), rate gyro at 14 m; no filter, no delay"
  - "gains scheduled at every flight state: the rigid pitch pair at omega_c = max(2, 1.2 sqrt(-k/J)) rad/s, zeta_c = 0.9; the first bending mode phase stabilised, the higher ones gain stabilised"
model: body-frame
control:
  gimbal_station: 40.0        # m from the nose: the tail
  actuator: {omega: 50.0, zeta: 0.7}
  attitude_sensor: 20.0       # m from the nose
  rate_gyro: 14.0             # m from the nose
  delay: 0.0                  # s
  gains: scheduled
  design: {zeta_c: 0.9, factor: 1.2, minimum: 2.0}
  gain_scale: 1.0
  filters: []
  engine: {mass: 0.0, arm: 0.0, inertia: 0.0}
  requirements: {rigid_gain_db: 6, rigid_phase_deg: 30, bending_gain_db: 6, bending_phase_deg: 30}
