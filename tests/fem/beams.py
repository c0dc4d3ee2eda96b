"""Random non-uniform beams and flight states shared by the fem tests."""

import numpy as np
import torch

from fem.assembly import Loads, Properties
from fem.matrices import DTYPE
from fem.mesh import Mesh, Segment


def random_mesh(rng: np.random.Generator, p: int, nose: str = "free", tail: str = "free",
                split: bool = False) -> Mesh:
    segments = tuple(Segment(float(rng.uniform(0.3, 2.0)), int(rng.integers(1, 4)),
                             float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 2.0)),
                             float(rng.uniform(0.0, 0.1))) for _ in range(3))
    return Mesh(segments, p=p, nose=nose, tail=tail, split_quadrature=split)


def random_state(rng: np.random.Generator, mesh: Mesh, batch: int):
    """Properties varying per element and per member, loads with every term active.

    Returns the batched inputs and, per member, the loop oracle's dict inputs. The
    distributions are quadratic (P) and linear (dCN) in x so both rules are exact.
    """
    ne = mesh.n_elem
    arrays = {k: rng.uniform(0.5, 2.0, (batch, ne)) for k in ("EI", "rhoA", "rhoI")}
    arrays["rhoI"] *= 0.05
    arrays["rhoA_dot"] = -rng.uniform(0.0, 0.1, (batch, ne))
    arrays["rhoI_dot"] = -rng.uniform(0.0, 0.01, (batch, ne))
    scalars = {k: rng.uniform(0.2, 2.0, batch) for k in ("c", "cdot", "q", "f_t", "f_s")}
    P_coef = rng.uniform(-1, 2, (batch, 3))
    dCN_coef = rng.uniform(-1, 1, (batch, 2))
    x = mesh.x_quad[None]
    P = P_coef[:, :1, None] + P_coef[:, 1:2, None] * x + P_coef[:, 2:3, None] * x**2
    dCN = dCN_coef[:, :1, None] + dCN_coef[:, 1:2, None] * x
    t = lambda a: torch.as_tensor(a, dtype=DTYPE)  # noqa: E731
    props = Properties(*(t(arrays[k]) for k in ("EI", "rhoA", "rhoI", "rhoA_dot", "rhoI_dot")))
    loads = Loads(speed=t(scalars["c"]), acceleration=t(scalars["cdot"]),
                  dynamic_pressure=t(scalars["q"]), thrust=t(scalars["f_t"]),
                  nose_force=t(scalars["f_s"]), axial_force=t(P), normal_force_slope=t(dCN))
    members = []
    for b in range(batch):
        pc, dc = P_coef[b], dCN_coef[b]
        members.append((
            {k: arrays[k][b] for k in arrays},
            {"c": scalars["c"][b], "cdot": scalars["cdot"][b], "q": scalars["q"][b],
             "f_t": scalars["f_t"][b], "f_s": scalars["f_s"][b],
             "P": lambda x, pc=pc: pc[0] + pc[1] * x + pc[2] * x**2,
             "dCN": lambda x, dc=dc: dc[0] + dc[1] * x},
        ))
    return props, loads, members
