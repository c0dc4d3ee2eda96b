"""lvstab's jobs on top of the deterministic model (``fem``) and the statistics (``uq``,
``surrogates``), in rooms by the job a user has, each importing only those below it:

* :mod:`workflows.campaigns`: a Monte Carlo campaign and its storage (the campaign file,
  the directory, its manifest and repairs, the result columns, seeds, the dask cluster,
  one chunk's evaluation, the plain batch API);
* :mod:`workflows.studies`: the questions answered on top of campaigns (rare events,
  calibration to a modal test, surrogate jobs); they import campaigns;
* :mod:`workflows.reports`: the pages and plots, and the demo that ends in one; they
  import studies and campaigns;
* :mod:`workflows.interfaces`: lvstab for other tools (the UM-Bridge server, the
  OpenTURNS function); they import campaigns, never a report or the CLI;
* :mod:`workflows.cli`: the command line, a thin layer over all of them.

The modules ``workflows.api``, ``workflows.campaign``, ``workflows.config`` and
``workflows.openturns`` are the old paths of what the docs showed, kept for one
version: they re-export their new homes with a ``DeprecationWarning``.
"""
