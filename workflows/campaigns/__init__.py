"""A Monte Carlo campaign and its storage: the campaign file (``config``) and the test
article it may name (``modal_test``), the directory (``directory``: opening, checking,
the stored inputs), its ``manifest`` and ``recovery``, the result ``columns``, random
``seeds``, the dask ``cluster``, one chunk's evaluation (``evaluate``), the batch API
(``api``: ``lvstab.evaluate``) and the lifecycle (``lifecycle``: create, execute, run,
resume, summary).

It imports ``fem``, ``uq`` and ``lvstab``'s modules, never a study, a report, an
interface or the CLI. Nothing is imported here: ``import workflows.campaigns.columns``
loads that module alone (the CLI's start stays free of the numerics).
"""
