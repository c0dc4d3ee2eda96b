"""The launch vehicle in flight: its definition (:mod:`fem.flight.spec`) and numerical
model (:mod:`fem.flight.vehicle`), standard atmosphere, aerodynamics, ideal nozzle,
trajectories, flight states as assembler input (:mod:`fem.flight.states`), the model
form (:mod:`fem.flight.model_form`), the batched onset kernel (:mod:`fem.flight.onset`)
and the analyses of one vehicle (:mod:`fem.flight.sweep`). Built on the finite element
core (:mod:`fem`), which knows nothing of it.
"""
