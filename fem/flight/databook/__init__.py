"""A vehicle from its flight-control data book (docs/vehicle-format.md, "Data-book
vehicles"): at each flight point the rigid-body coefficients and the bending modes'
frequencies, damping, generalised masses, gimbal displacements and sensor slopes, the
way a launch-vehicle control team holds its vehicle.

``spec`` reads and checks the file (units and the source's sign conventions mapped onto
lvstab's), ``plant`` gives the loop its modal form at flight points (the same
:class:`fem.flight.loop.parts.Readings` a beam gives: one margin engine, one locus), and
``studies`` runs ``lvstab margins`` and ``lvstab locus`` on it.
"""
