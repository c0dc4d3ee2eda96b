"""A campaign's lognormal random field of the stiffness (``fields.stiffness``,
docs/campaign-format.md): its block, the names of its Karhunen-Loeve coefficients
(``fields/stiffness/1`` ...: standard normal inputs like the others), its expansion on
the vehicle's mesh, and how a stored config without its later keys is read.
"""

from dataclasses import replace
from typing import Literal

import numpy as np
from pydantic import Field

from lvstab.errors import InputError
from lvstab.schema import Strict
from uq.fields import KERNELS, KarhunenLoeve


class StiffnessField(Strict):
    """A lognormal field ``EI(x) = EI_file(x) exp(std g(x))``, ``g`` of unit variance
    before truncation. Its truncated expansion keeps ``variance_share`` of the variance
    on the whole (pointwise about that, less near the ends); ``renormalise: true``
    scales each point back to ``std`` (the choice when ``std`` is a measured pointwise
    spread). The default, ``false``, keeps the expansion as truncated (docs/model.md,
    "Stiffness as a random field")."""

    std: float = Field(gt=0, le=1)  # of the log-field
    correlation_length: float = Field(gt=0)  # m
    kernel: Literal[KERNELS] = "exponential"
    variance_share: float = Field(0.95, gt=0, le=1)
    terms: int | None = Field(None, ge=1, le=500)  # None: fixed by bound() on the vehicle
    renormalise: bool = False  # each point's truncated variance scaled back to std^2
    # the kernel integrated over the elements (Galerkin) or taken at their centres (the
    # Nystroem form of the campaigns made before this key: theirs when it is missing)
    quadrature: Literal["elements", "centres"] = "elements"


class Fields(Strict):
    stiffness: StiffnessField | None = None


FIELD_PREFIX = "fields/stiffness/"


FIELD_KEYS_BEFORE = {"renormalise": False, "quadrature": "centres"}
"""The stiffness field's later keys, at what a campaign stored before them meant: a
stored config without one is read so (:func:`stored_form`) and written without it
(``CampaignConfig.normalised``), so its hash and its results stay as they were."""


def stored_form(data):
    """A stored config's data as it was meant: a stiffness field without a key of
    :data:`FIELD_KEYS_BEFORE` takes that key's earlier value (not today's default), and a
    config without ``test_article`` records none (campaigns made before the key)."""
    if isinstance(data, dict) and "test_article" not in data:
        data = {**data, "test_article": None}
    field = ((data.get("fields") or {}).get("stiffness") if isinstance(data, dict) else None)
    if not isinstance(field, dict):
        return data
    field = {**FIELD_KEYS_BEFORE, **field}
    return {**data, "fields": {**data["fields"], "stiffness": field}}


def coefficient_names(terms: int) -> list[str]:
    """The stiffness field's inputs: ``fields/stiffness/1`` ... ``fields/stiffness/terms``."""
    return [f"{FIELD_PREFIX}{k}" for k in range(1, terms + 1)]


def stiffness_expansion(field: StiffnessField, spec) -> KarhunenLoeve:
    """The field's Karhunen-Loeve expansion on the vehicle's mesh (element centres,
    lengths as weights): cut at its ``terms`` if fixed, else by ``variance_share``."""
    from uq.fields import karhunen_loeve

    lengths = np.concatenate([[s.length / s.elements] * s.elements for s in spec.segments])
    centres = np.cumsum(lengths) - lengths / 2
    m = field.terms
    if m is not None and m > lengths.size:
        raise InputError(f"fields.stiffness.terms: expected at most the mesh's "
                         f"{lengths.size} elements, got {m}")
    edges = np.concatenate([[0.0], np.cumsum(lengths)])
    kl = karhunen_loeve(centres, lengths, std=field.std,
                        correlation_length=field.correlation_length, kernel=field.kernel,
                        variance_share=field.variance_share if m is None else 1.0,
                        edges=edges if field.quadrature == "elements" else None)
    if m is not None:
        kl = replace(kl, eigenvalues=kl.all_eigenvalues[:m], modes=kl.modes[:, :m])
    return replace(kl, renormalised=field.renormalise)
