"""The onset search: the batched kernel that finds where a flexible mode goes unstable.

The eigen-solver of many flight states at once, open or closed loop (``solver``), the
march over the Mach grid (``march``), the bisection of a bracket (``bisection``), each
branch's onset (``branch_onsets``), what lies beyond the sweep's end (``beyond_end``),
the onset itself (``onset``: :func:`onset_mach`) and its gradients (``gradient``).

Imports: ``lvstab``, ``fem``, :mod:`fem.flight.definition`, :mod:`fem.flight.ascent` and
:mod:`fem.flight.loop`.
"""
