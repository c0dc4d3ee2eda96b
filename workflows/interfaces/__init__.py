"""lvstab for other tools: the onset model as a UM-Bridge server (``umbridge_server``,
``lvstab serve``) and as an OpenTURNS function and distribution
(``openturns_adapter``).

An interface imports campaigns (the batch API), never a study, a report or the CLI.
"""
