"""The assembled system's matrices and their dtype.

``M d'' + C d' + K d = 0`` for a batch of beams and flight states (:class:`Matrices`),
float64 (:data:`DTYPE`), and the batch block size of the per-state temporaries
(:data:`BLOCK_STATES`).
"""

from dataclasses import dataclass

import torch

DTYPE = torch.float64


BLOCK_STATES = 64  # flight states per block where per-state temporaries are large


@dataclass(frozen=True)
class Matrices:
    """Assembled system ``M d'' + C d' + K d = 0``: each `batch x ndof x ndof` float64."""

    M: torch.Tensor
    C: torch.Tensor
    K: torch.Tensor
