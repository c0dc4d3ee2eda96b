"""The attitude loop at flight states: where a control engineer changes the loop.

The control law's numbers at a batch of states (``law``), what a plant hands the loop
and the loop's parts (``parts``), the block built on a beam (``control``: the schedule,
the centre of mass it pitches about), the loop in modal form (``residues``), the
crossings (``crossings``), the margins at states (``margins``) and along trajectories
(``trajectory_margins``), the root locus (``locus``) and the closed loop's responses
(``responses``).

Imports: ``lvstab``, ``fem``, :mod:`fem.flight.definition` and :mod:`fem.flight.ascent`.
"""
