# A design study (docs/design.md) on NASA CR-826's case B (docs/examples/cr826-case-b.yaml):
# "Obviously, Case B is unsatisfactory ... The simplest solution is to introduce some
# phase lead in the vicinity of 30-50 rad/sec" (CR-826, p. 67). A lead filter is added
# to the loop at the footnote's K_A = 1.8, its corner frequencies the design variables;
# the bending frequency is uncertain by 1 %. Run: lvstab design docs/examples/cr826-case-b-lead.yaml --out runs/case-b
vehicle: cr826-case-b.yaml
parameters:
  flight_points/0/modes/0/frequency: {dist: normal, mean: 41.1, std: 0.411}   # rad/s
design: {method: lhs, samples: 64, seed: 2026}
study:
  filters:
    lead:
      - {type: lead, omega_zero: {low: 5.0, high: 60.0, log: true},
         omega_pole: {low: 30.0, high: 400.0, log: true}}
  trials: 60
  seed: 1
  confirm_samples: 1024
