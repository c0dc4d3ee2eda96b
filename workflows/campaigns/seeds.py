"""Named random streams derived from a campaign's one root seed.

Every random choice a campaign's later jobs make (which surrogate samples to verify,
the Sobol design, the active-learning candidates, the training split and initial
weights, the rare-event methods' samples) comes from a stream
``numpy.random.SeedSequence(root, spawn_key=(key,))``
with ``key`` a stable number for the stream's name, so the results are reproducible
from the campaign directory alone (its ``design.seed``) and no two streams overlap.

>>> stream(2026, "train") == stream(2026, "train") != stream(2026, "verify")
True
"""

import zlib

import numpy as np

STREAMS = ("verify", "sobol", "refine", "train", "report", "rare")


def _key(name: str) -> int:
    return zlib.crc32(name.encode())


def sequence(root: int, name: str) -> np.random.SeedSequence:
    """The seed sequence of stream ``name`` (a name of :data:`STREAMS`, optionally with a
    suffix: ``"refine/3"`` for round 3)."""
    if name.split("/")[0] not in STREAMS:
        raise ValueError(f"stream: expected a name among {', '.join(STREAMS)}, got {name!r}")
    return np.random.SeedSequence(int(root), spawn_key=(_key(name),))


def stream(root: int, name: str) -> int:
    """An integer seed drawn from the stream (for APIs that take an ``int``)."""
    return int(sequence(root, name).generate_state(1, dtype=np.uint32)[0])


def generator(root: int, name: str) -> np.random.Generator:
    return np.random.default_rng(sequence(root, name))
