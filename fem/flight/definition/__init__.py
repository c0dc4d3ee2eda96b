"""The vehicle described: what it is, before it flies.

The vehicle file and its validation (``spec``, the control block's ``control_spec``,
the ``stick`` table), the numerical vehicle built from it (``vehicle``: mesh, masses,
motor, the built-in vehicles), its physics models (``propulsion``, ``aerodynamics``,
``atmosphere``), its liquid (``tanks``, with the slosh model of ``slosh``), the model
form presets (``model_form``) and the control block's numbers as vehicle paths
(``control_paths``).

Imports: ``lvstab`` and the finite element core ``fem``; nothing else of ``fem.flight``.
"""
