"""Case files: any beam problem of the spec's section 9 form, as a batched evaluator.

See ``docs/case-format.md``. A :class:`Case` holds a validated file; :meth:`Case.matrices`
assembles it for a batch of load multipliers or speeds (``--vary load|speed``), and
:meth:`Case.evaluator` wraps that as the ``params -> eigenvalues`` function the
tracker and the critical search take.
"""

from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import Field, model_validator

from fem.assembly import Loads, Properties, element_system
from fem.eigen import ReducedBasis, ReducedSolution, eigenvalues
from fem.element_system import ElementSystem
from fem.matrices import DTYPE, Matrices
from fem.mesh import Mesh, Segment
from fem.terms import ALL_TERMS
from lvstab.errors import InputError
from lvstab.schema import Strict, load_model, validate


class SegmentSpec(Strict):
    """A beam segment: its length, element count and uniform section properties."""

    length: float = Field(gt=0)
    elements: int = Field(ge=1)
    EI: float = Field(gt=0)
    rhoA: float = Field(gt=0)
    rhoI: float = Field(0.0, ge=0)
    radius: float = 0.0
    rhoA_dot: float = 0.0
    rhoI_dot: float = 0.0


class Ends(Strict):
    """Boundary conditions at the nose and the tail."""

    nose: Literal["free", "pinned", "clamped"] = "free"
    tail: Literal["free", "pinned", "clamped"] = "free"


class BeamSpec(Strict):
    """The beam: element degree ``p`` and its segments, nose to tail."""

    p: int = Field(3, ge=3, le=8)
    segments: list[SegmentSpec] = Field(min_length=1)
    ends: Ends = Ends()


class EndValues(Strict):
    """A value at each end (nose, tail)."""

    nose: float = 0.0
    tail: float = 0.0


class Table(Strict):
    """A tabulated distribution: ``x`` in metres from the nose, increasing."""

    x: list[float] = Field(min_length=2)
    value: list[float] = Field(min_length=2)

    @model_validator(mode="after")
    def _increasing(self) -> "Table":
        if len(self.x) != len(self.value):
            raise ValueError("x and value must have the same length")
        if np.any(np.diff(self.x) <= 0):
            raise ValueError("x must be strictly increasing")
        return self


Distribution = float | EndValues | Table


def distribution_at(spec: Distribution, x: np.ndarray, length: float) -> np.ndarray:
    """A constant, a linear nose-to-tail ramp, or a table, evaluated at ``x``."""
    if isinstance(spec, EndValues):
        return spec.nose + (spec.tail - spec.nose) * x / length
    if isinstance(spec, Table):
        return np.interp(x, spec.x, spec.value)
    return np.full_like(x, float(spec))


class LoadSpec(Strict):
    """The loads: axial force distribution, end followers, aerodynamics and velocity terms."""

    axial_force: Distribution = 0.0
    follower: EndValues = EndValues()
    speed: float = 0.0
    acceleration: float = 0.0
    dynamic_pressure: float = Field(0.0, ge=0)
    normal_force_slope: Distribution = 0.0


class DampingSpec(Strict):
    """Modal damping ``zeta`` at ``omega1`` (default the first elastic frequency)."""

    zeta: float = Field(0.0, ge=0)
    omega1: float | None = Field(None, gt=0)


class OutputSpec(Strict):
    """How eigenvalues are reported (dimensional or nondimensional)."""

    nondimensional: bool = False


class CaseSpec(Strict):
    """A case file: beam, loads, terms, damping and output."""

    beam: BeamSpec
    loads: LoadSpec = LoadSpec()
    damping: DampingSpec = DampingSpec()
    terms: dict[str, bool] = Field(default_factory=dict)
    output: OutputSpec = OutputSpec()

    @model_validator(mode="after")
    def _known_terms(self) -> "CaseSpec":
        unknown = sorted(set(self.terms) - set(ALL_TERMS))
        if unknown:
            raise ValueError(f"terms: unknown term {unknown[0]!r}; allowed: "
                             + ", ".join(ALL_TERMS))
        return self


VARY = ("load", "speed")


class Case:
    """A validated case file and the beam it describes."""

    def __init__(self, spec: CaseSpec) -> None:
        self.spec = spec
        b = spec.beam
        self.mesh = Mesh(tuple(Segment(s.length, s.elements, s.EI, s.rhoA, s.rhoI, s.radius)
                               for s in b.segments), p=b.p, nose=b.ends.nose, tail=b.ends.tail)
        self.terms = tuple(name for name in ALL_TERMS if spec.terms.get(name, True))

    @classmethod
    def load(cls, path: str | Path) -> "Case":
        """The case in a YAML file (:class:`InputError` naming the field)."""
        return cls(load_model(CaseSpec, path))

    @classmethod
    def from_dict(cls, data: dict) -> "Case":
        """The case of an already parsed mapping."""
        return cls(validate(CaseSpec, data))

    @property
    def scale(self) -> float:
        """``(rhoA l^4 / EI)^(1/2)`` of the first segment if non-dimensional output, else 1."""
        if not self.spec.output.nondimensional:
            return 1.0
        first = self.spec.beam.segments[0]
        return float(np.sqrt(first.rhoA * self.mesh.length**4 / first.EI))

    def properties(self, batch: int) -> Properties:
        """Section properties at the quadrature points, repeated for ``batch`` members."""
        def rows(name: str) -> torch.Tensor:
            values = np.array([getattr(s, name) for s in self.spec.beam.segments])
            return torch.as_tensor(values[self.mesh.segment_of], dtype=DTYPE).expand(batch, -1)
        return Properties(rows("EI"), rows("rhoA"), rows("rhoI"), rows("rhoA_dot"),
                          rows("rhoI_dot"))

    def matrices(self, vary: str | None = None, values: np.ndarray | None = None) -> Matrices:
        """Assembled matrices for each value of the varied quantity: `batch x ndof x ndof`.

        ``vary="load"`` multiplies the axial force and follower forces by each value;
        ``vary="speed"`` sets the speed to it; ``None`` assembles the file as it is.
        """
        return self.system(vary, values).matrices()

    def system(self, vary: str | None = None, values: np.ndarray | None = None
               ) -> ElementSystem:
        """The element matrices behind :meth:`matrices` (same arguments)."""
        if vary not in (None, *VARY):
            raise ValueError(f"vary: expected one of {', '.join(VARY)}, got {vary!r}")
        values = np.array([1.0]) if values is None else np.asarray(values, dtype=float)
        batch = values.size
        ld = self.spec.loads
        x = self.mesh.x_quad
        P = distribution_at(ld.axial_force, x, self.mesh.length)
        load_factor = values if vary == "load" else np.ones(batch)
        speed = values if vary == "speed" else np.full(batch, ld.speed)
        t = lambda a: torch.as_tensor(a, dtype=DTYPE)  # noqa: E731
        loads = Loads(
            speed=t(speed), acceleration=ld.acceleration, dynamic_pressure=ld.dynamic_pressure,
            thrust=t(load_factor * ld.follower.tail), nose_force=t(load_factor * ld.follower.nose),
            axial_force=t(load_factor[:, None, None] * P[None]),
            normal_force_slope=t(distribution_at(ld.normal_force_slope, x, self.mesh.length))[None]
            .expand(batch, -1, -1),
        )
        d = self.spec.damping
        return element_system(self.mesh, self.properties(batch), loads, terms=self.terms,
                              zeta=d.zeta, omega1=d.omega1)

    def eigenvalues(self) -> np.ndarray:
        """State eigenvalues in the output units, sorted by modulus: `2 ndof` complex."""
        return eigenvalues(self.matrices())[0].numpy() * self.scale

    def reduced(self, k: int) -> ReducedSolution:
        """The file's eigenvalues in its first ``k`` undamped stationary modes.

        The modes are those of the switched-on mass terms and ``K_E``, rigid-body modes
        included; the solve applies the modal-truncation correction and error estimate
        of :meth:`ReducedBasis.solve`; eigenvalues in the output units, `1 x 2k`.
        """
        if not 1 <= k < self.mesh.ndof:
            raise InputError(f"--reduced: expected a number of modes in 1..{self.mesh.ndof - 1} "
                             f"(the case has {self.mesh.ndof} dofs), got {k}")
        if "K_E" not in self.terms:
            raise InputError("--reduced: the stationary modes need terms.K_E on")
        basis = ReducedBasis.of_beam(self.mesh, self.properties(1), k, self.terms)
        solution = basis.solve(self.system())
        return ReducedSolution(solution.values * self.scale, solution.corrected * self.scale,
                               solution.error)

    def evaluator(self, vary: str) -> Callable[[np.ndarray], np.ndarray]:
        """``params (n_points) -> eigenvalues (n_points x 2 ndof)`` in output units."""
        def evaluate(params: np.ndarray) -> np.ndarray:
            return eigenvalues(self.matrices(vary, params)).numpy() * self.scale
        return evaluate
