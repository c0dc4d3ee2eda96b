"""The article of a modal survey (ground vibration test): the vehicle at rest.

The test article is the vehicle standing still, undamped, at a stated propellant load
(the fraction ``load`` of its propellant on board, burned as in flight: uniformly
over the motor), free-free or on a soft spring (``suspension``: stiffness in N/m at a
station); its modes are the stationary modes of spec section 4, ``K phi = omega^2 M
phi`` with ``K = K_E`` (plus the spring). Mode ``k`` (1, 2, ...) is the ``k``-th mode
above the two lowest, the rigid-body modes of the free-free beam or, on a spring, its
suspension modes (which must lie below the first bending mode).

What a test informs is the stiffness: per sample a log-multiplier of ``EI`` element
by element (`n x n_elem`: ``log s`` on every element, a segment's ``log(E/rho)``
ratio on its elements, a stiffness field's values). The mass is the article's own
and shared, so ``M = L L^T`` is factored once and each element's whitened stiffness
``S_e = L^-1 K_e L^-T`` computed once: a sample's modes are the eigenpairs of ``S =
sum_e m_e S_e (+ S_spring)``, one symmetric eigen-solution each, batched, and the
frequencies' derivatives follow from the modes: ``d omega_k^2 / d log m_e = m_e v_k^T
S_e v_k`` (``dlambda = phi^T dK phi``, mass unchanged).

>>> from fem.flight.definition.vehicle import default_vehicle
>>> article = Article.of(default_vehicle())
>>> round(float(article.frequencies(np.zeros((1, article.n_elem)), 1)[0, 0]), 2)
11.34
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from fem.assembly import assemble
from fem.flight.ascent.coefficients import TABLE
from fem.flight.definition.vehicle import Vehicle
from fem.matrices import DTYPE
from fem.modes import cholesky
from lvstab.errors import InputError, field_error

N_LOW = 2  # rigid-body (free-free) or suspension modes below mode 1


def liquid(vehicle, burned: float) -> torch.Tensor | float:
    """The article's tank liquid, frozen where its model puts it with ``burned`` kg of
    propellant gone (:func:`fem.flight.definition.tanks.frozen_liquid`; the nominal fill: a
    campaign's samples' own fills are not in their articles); 0 without tanks."""
    if not vehicle.tanks:
        return 0.0
    from fem.flight.definition.tanks import frozen_liquid

    return frozen_liquid(vehicle, burned)


@dataclass(frozen=True)
class Suspension:
    """A soft spring holding the article: ``stiffness`` (N/m) at ``station`` (m from
    the nose), acting on the deflection there."""

    stiffness: float
    station: float


@dataclass(frozen=True)
class SurveyModes:
    """Modes ``1..k`` of a batch of articles: ``frequency_hz`` (`n x k`), the mode
    shapes' deflections at the stations (`n x k x n_stations`, each mode scaled to a
    largest deflection of +1; ``None`` without stations), and ``dlog_frequency``
    (`n x k x n_elem`: ``d log f_k / d log m_e``, the share of mode ``k``'s strain
    energy in element ``e``; ``None`` unless asked)."""

    frequency_hz: np.ndarray
    shapes: np.ndarray | None = None
    dlog_frequency: np.ndarray | None = None


@dataclass(frozen=True)
class Article:
    """The test article of ``vehicle`` (:mod:`fem.flight.studies.modal_survey`): ``load`` the
    fraction of propellant on board (1 full, 0 empty), ``suspension`` ``None`` for
    free-free."""

    vehicle: Vehicle
    load: float = 1.0
    suspension: Suspension | None = None

    @classmethod
    def of(cls, vehicle: Vehicle, load: float = 1.0,
           suspension: Suspension | None = None) -> "Article":
        """The article, checked: ``load`` in 0..1, the suspension's stiffness positive,
        its station on the vehicle and its modes below the first bending mode."""
        if not 0.0 <= load <= 1.0:
            raise field_error("article.propellant", "full, empty or a fraction 0..1", load)
        article = cls(vehicle, float(load), suspension)
        if suspension is not None:
            if not np.isfinite(suspension.stiffness) or suspension.stiffness <= 0:
                raise field_error("boundary.suspended.stiffness", "a positive number (N/m)",
                                  suspension.stiffness)
            length = vehicle.mesh.length
            if not 0.0 <= suspension.station <= length * (1 + 1e-12):
                raise field_error("boundary.suspended.station",
                                  f"a station 0..{length:g} m from the nose",
                                  suspension.station)
            # the rigid body on the spring: its mode from the spring's energy in the
            # free-free rigid modes, against the first free-free bending mode
            omega2, V = np.linalg.eigh(article._S.sum(0).numpy())
            rigid = V[:, :N_LOW]
            bounce = np.sqrt(np.linalg.eigvalsh(rigid.T @ article._whitened_spring @ rigid)[-1])
            if bounce >= 0.5 * np.sqrt(omega2[N_LOW]):
                raise InputError(
                    f"boundary.suspended.stiffness: the suspension mode ({bounce / 2 / np.pi:.3g}"
                    f" Hz) must lie well below the first bending mode "
                    f"({np.sqrt(omega2[N_LOW]) / 2 / np.pi:.3g} Hz: at most half of it), got "
                    f"{suspension.stiffness:g} N/m")
        return article

    @property
    def n_elem(self) -> int:
        return self.vehicle.mesh.n_elem

    @cached_property
    def _factor(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``L`` (``M = L L^T``) and the elements' stiffness matrices ``K_e`` at the
        file's ``EI`` (`n_elem x ndof x ndof`)."""
        v, mesh = self.vehicle, self.vehicle.mesh
        burned = (1.0 - self.load) * v.propellant_mass
        props = TABLE.at_rest(v, np.ones(mesh.n_elem), burned=burned)
        EI = torch.diag(props.EI[0])  # row e: element e's own EI, the others zero
        one = type(props)(EI, props.rhoA, props.rhoI)
        mats = assemble(mesh, one, terms={"M_T", "M_R", "K_E"})
        return cholesky(mats.M[:1] + liquid(v, burned)), mats.K

    @cached_property
    def _S(self) -> torch.Tensor:
        """``S_e = L^-1 K_e L^-T``: `n_elem x ndof x ndof`."""
        L, K = self._factor
        L = L.expand(K.shape[0], -1, -1)
        half = torch.linalg.solve_triangular(L, K, upper=False)
        S = torch.linalg.solve_triangular(L, half.transpose(-1, -2), upper=False)
        return (S + S.transpose(-1, -2)) / 2

    @cached_property
    def _S_flat(self) -> torch.Tensor:
        """``S_e`` as rows: `n_elem x ndof^2`."""
        return self._S.reshape(self.n_elem, -1).contiguous()

    @cached_property
    def spring(self) -> torch.Tensor:
        """The suspension's stiffness matrix ``k r r^T`` (``r`` reads the deflection at its
        station; zero free-free): `ndof x ndof`."""
        ndof = self.vehicle.mesh.ndof
        if self.suspension is None:
            return torch.zeros((ndof, ndof), dtype=DTYPE)
        r = torch.as_tensor(self.vehicle.mesh.reader(self.suspension.station, 0), dtype=DTYPE)
        return self.suspension.stiffness * torch.outer(r, r)

    @cached_property
    def _whitened_spring(self) -> np.ndarray:
        """``L^-1 k r r^T L^-T`` of the suspension (zero free-free): `ndof x ndof`."""
        L = self._factor[0][0]
        half = torch.linalg.solve_triangular(L, self.spring, upper=False)
        return torch.linalg.solve_triangular(L, half.T, upper=False).numpy()

    def stations_checked(self, stations) -> np.ndarray:
        """``stations`` as an array, each on the vehicle (else a one-line error)."""
        stations = np.asarray(stations, dtype=float).ravel()
        length = self.vehicle.mesh.length
        bad = stations[~((stations >= 0) & (stations <= length * (1 + 1e-12)))]
        if bad.size:
            raise field_error("shapes.stations", f"stations 0..{length:g} m from the nose",
                              float(bad[0]))
        return stations

    def frequencies(self, log_multiplier: np.ndarray, k: int) -> np.ndarray:
        """Modes ``1..k``'s frequencies (Hz, `n x k`) of ``EI`` times ``exp(log_multiplier)``
        (`n x n_elem`)."""
        return self.modes(log_multiplier, k).frequency_hz

    def modes(self, log_multiplier: np.ndarray, k: int, stations=None, *,
              derivatives: bool = False) -> SurveyModes:
        """Modes ``1..k`` of every sample (:class:`SurveyModes`), batched: one symmetric
        eigen-solution per sample (eigenvalues only without stations or derivatives)."""
        m = np.exp(np.atleast_2d(np.asarray(log_multiplier, dtype=float)))
        if m.shape[1] != self.n_elem:
            raise InputError(f"log_multiplier: expected `n x {self.n_elem}`, got {m.shape}")
        ndof = self.vehicle.mesh.ndof
        if not 1 <= k <= ndof - N_LOW:
            raise field_error("modes", f"mode numbers 1..{ndof - N_LOW}", k)
        S = (torch.as_tensor(m, dtype=DTYPE) @ self._S_flat).reshape(-1, ndof, ndof)
        if self.suspension is not None:
            S = S + torch.as_tensor(self._whitened_spring)
        wanted = slice(N_LOW, N_LOW + k)
        if stations is None and not derivatives:
            omega2 = torch.linalg.eigvalsh(S)[:, wanted].numpy()
            return SurveyModes(_hz(omega2))
        omega2, V = torch.linalg.eigh(S)
        omega2, V = omega2[:, wanted], V[:, :, wanted]
        shapes = dlog = None
        if stations is not None:
            R = np.stack([self.vehicle.mesh.reader(x, 0) for x in self.stations_checked(stations)])
            Phi = torch.linalg.solve_triangular(self._factor[0][0].T, V, upper=True)
            shapes = np.einsum("sd,ndk->nks", R, Phi.numpy())
            peak = np.take_along_axis(shapes, np.abs(shapes).argmax(-1)[..., None], -1)
            shapes = shapes / np.where(peak == 0, 1.0, peak)
        if derivatives:  # d omega^2 / d log m_e = m_e v^T S_e v; d log f = that / (2 omega^2)
            SV = torch.einsum("edf,nfk->nedk", self._S, V)  # two operands: one fixed order
            energy = (V[:, None] * SV).sum(2).transpose(1, 2).numpy() * m[:, None, :]
            dlog = energy / (2 * omega2.numpy()[:, :, None])
        return SurveyModes(_hz(omega2.numpy()), shapes, dlog)


def _hz(omega2: np.ndarray) -> np.ndarray:
    return np.sqrt(np.clip(omega2, 0.0, None)) / (2 * np.pi)


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The modal assurance criterion of shapes ``a`` (`k_a x s`) against ``b`` (`k_b x
    s`): `k_a x k_b`, ``|a.b|^2 / (a.a b.b)`` (1: the same shape up to scale)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    num = (a @ b.T) ** 2
    return num / np.outer(np.sum(a * a, 1), np.sum(b * b, 1))


MASS_FIELDS = frozenset({"rhoA0", "I2_over_A", "propellant_mass"})


def fleet_frequencies(article: Article, fleet, stiffness_scale: np.ndarray, k: int,
                      general: bool = False) -> np.ndarray:
    """Modes ``1..k``'s frequencies (Hz, `n x k`) of the test articles of a fleet's
    samples (:class:`fem.flight.ascent.variants.Fleet` of ``article.vehicle``) with their
    stiffness scales (`n`; not positive: NaN). Samples sharing the article's mass take
    the whitened route (:meth:`Article.frequencies`); a fleet whose samples change the
    mass (or ``general``) assembles and solves each sample's own ``K phi = omega^2 M
    phi``."""
    s = np.broadcast_to(np.asarray(stiffness_scale, dtype=float), (fleet.n,))
    ok = np.isfinite(s) & (s > 0)
    s = np.where(ok, s, 1.0)
    base = article.vehicle.mesh.element_values("EI")
    out = np.full((fleet.n, k), np.nan)
    if not ok.any():
        return out
    rows = np.flatnonzero(ok)
    EI0 = fleet.full("EI0", rows)
    if not general and not (fleet.varied & MASS_FIELDS):
        lm = np.log(EI0 / base[None]) + np.log(s[rows])[:, None]
        out[rows] = article.frequencies(lm, k)
        return out
    from fem.modes import stationary_modes

    v = article.vehicle
    burned = (1.0 - article.load) * np.broadcast_to(
        np.asarray(fleet.rows("propellant_mass", rows), dtype=float), (rows.size,))
    props = TABLE.at_rest(v, s[rows], burned, fleet=fleet, sample=rows)
    mats = assemble(v.mesh, props, terms={"M_T", "M_R", "K_E"})
    if v.tanks:  # each row's liquid, frozen once per distinct propellant load
        frozen = {b: liquid(v, b) for b in np.unique(burned)}
        M = mats.M + torch.stack([frozen[b] for b in burned])
    else:
        M = mats.M
    omega2, _ = stationary_modes(M, mats.K + article.spring)
    out[rows] = _hz(omega2[:, N_LOW:N_LOW + k].numpy())
    return out
