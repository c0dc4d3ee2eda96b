"""The vehicle in time: the linear time-varying loop along the trajectory.

The frozen-time answers (eigenvalues and margins at fixed flight states) assume the
flight state stands still; here the same matrices follow the trajectory in time and
the response is integrated (``integrator``: the exponential midpoint rule), the states
scheduled along the burn (``schedule``: each sample's Mach number at each time, the
closed or open loop's state matrix at nodes, interpolated between them), and the
response read out (``simulate``: attitude, rate, gimbal angle, modal coordinates,
sensors, slosh, bending moments; initial conditions, an attitude command, a gust).

Imports: every room of :mod:`fem.flight` below it (definition, ascent, loop, search).
"""
