"""The vehicle in flight: its ascent and the flight states along it.

Trajectories from lift-off to burnout (``trajectory``), the flight states as the
assembler's input (``states``), the uncertain parameters and their resolution
(``parameters``), the coefficient table that says how each one scales a coefficient
(``coefficients``), sample-by-sample vehicles (``variants``: fleets of vehicle paths)
and the reduced route's fixed parts (``reduced``, with its modal basis).

Imports: ``lvstab``, ``fem`` and :mod:`fem.flight.definition`.
"""
