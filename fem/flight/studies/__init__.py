"""Studies of one vehicle built on the onset search and the loop.

Mach and thrust sweeps and the terms table (``sweep``), the comparison with the paper
(``paper``), the model form's checks (``checks``), the loop's margins along the
trajectory with the placement sweep, the frequency rule and a vehicle's locus
(``margin_studies``), the modal survey of a test article (``modal_survey``) and
many loop designs scored on one frozen plant (``loop_design``).

Imports: every room of :mod:`fem.flight` below it (definition, ascent, loop, search).
"""
