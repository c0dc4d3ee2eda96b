# The built-in `default-liquid`: the built-in `default-controlled` vehicle (its loop
# unchanged) with a liquid propellant tank in stage 2, whose slosh the loop must hold
# too. docs/control.md "Slosh" says how it was chosen and what its margins are.
name: two-stage vehicle of Trikha et al. (Table 2) with its attitude loop and a liquid tank
assumptions:
  - "stage 2 holds a flat-bottomed cylindrical tank of RP-1 (810 kg/m^3), radius 0.4 m, 6 m long, its bottom at the stage's aft end (22 m), filled to 90 % (2198 kg of the stage's 9828 kg): an inner tank whose first slosh mode (31-34 rad/s under the vehicle's 20-25 g) stays above the rigid loop's crossover (4-17 rad/s)"
  - "the slosh is the tank's first antisymmetric mode as a spring-mass (NASA SP-106; docs/vehicle-format.md), ring baffles damping it at 2 % of critical; the tank does not drain (the upper stage does not burn in first-stage flight)"
tanks:
  - name: stage 2 tank
    segment: stage 2
    radius: 0.4          # m
    density: 810.0       # kg/m^3, RP-1
    fill: 0.9            # of the tank's 6 m
    length: 6.0          # m
    bottom: 22.0         # m from the nose: stage 2's aft end
    damping: 0.02        # ring baffles
    modes: 1
