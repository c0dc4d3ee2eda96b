"""Uncertainty quantification: input spaces, sampling, estimators, reliability, sensitivity.

Independent of the finite element model and the workflows: a model is anything that
maps an input table to onset predictions (:class:`uq.model.Model`).
"""
