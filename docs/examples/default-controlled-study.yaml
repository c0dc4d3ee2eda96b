# A design study (docs/design.md) on the built-in default-controlled vehicle over the
# uncertain inputs of docs/control.md's controlled campaign (stiffness, the rate gyro's
# station, the actuator's bandwidth): the schedule's design numbers and an added filter
# chosen so that every margin holds at every flight state with the highest probability,
# with the attitude command's step kept (no design buys its margins with a sluggish or
# ringing rigid loop: rise within 1 s, overshoot within 60 % at three flight states).
# Run: lvstab design docs/examples/default-controlled-study.yaml --out runs/design
vehicle: default-controlled
parameters:
  stiffness_scale: {dist: normal, mean: 1.0, std: 0.05}
  control/rate_gyro: {dist: normal, mean: 14.0, std: 1.0}
  control/actuator/omega: {dist: normal, mean: 50.0, std: 5.0}
design: {method: lhs, samples: 256, seed: 2026}
study:
  variables:
    control/design/factor: {low: 0.8, high: 2.5}
    control/design/zeta_c: {low: 0.5, high: 0.95}
    control/design/minimum: {low: 1.0, high: 4.0}
  filters:
    none: []
    lead:
      - {type: lead, omega_zero: {low: 20.0, high: 120.0, log: true},
         omega_pole: {low: 60.0, high: 600.0, log: true}}
    lowpass:
      - {type: lowpass, omega: {low: 100.0, high: 500.0, log: true}, zeta: 0.7}
  steps: {at: [0.5, 1.5, 2.5], rise_time_max: 1.0, overshoot_max: 0.6}
  trials: 100
  jobs: 2
  seed: 1
  confirm_samples: 1024
