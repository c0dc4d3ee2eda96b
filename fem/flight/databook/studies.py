"""``lvstab margins`` and ``lvstab locus`` on a data-book vehicle: the same margin
engine (:func:`fem.flight.loop.trajectory_margins.margins_at`), frequency rule
(:func:`fem.flight.studies.margin_studies.rule_table`), locus (:mod:`fem.flight.loop.locus`) and
onset search (:func:`fem.critical.critical_parameter`) as a beam's, at the book's
flight points or between them."""


import numpy as np
import torch

from fem.critical import critical_parameter
from fem.feedback import closed_loop
from fem.flight.databook.plant import DataBook
from fem.flight.loop.locus import Locus, _label, root_locus
from fem.flight.loop.residues import N_BENDING
from fem.flight.loop.trajectory_margins import margins_at
from lvstab.errors import InputError


def axis_grid(book: DataBook, points: int | None) -> np.ndarray:
    """The book's own flight points, or ``points`` evenly between its first and last."""
    if points is None:
        return book.points.copy()
    if book.points.size == 1:
        raise InputError("--points: the data book has one flight point; nothing between")
    return np.linspace(book.points[0], book.points[-1], points)


def book_margins(book: DataBook, points: int | None = None, *,
                 frequency_factors: np.ndarray | None = None):
    """The margins (:class:`fem.flight.loop.trajectory_margins.TrajectoryMargins`, one
    sample) at the book's flight points (or ``points`` between them)."""
    at = axis_grid(book, points)
    m, parts = book.loop_parts(at)
    return margins_at(m, parts, at[None], book.requirements, book.omega1,
                      frequency_factors=frequency_factors, axis=book.axis)


def closed_loop_onset(book: DataBook, n_grid: int = 41) -> dict:
    """The first axis value (time or Mach) where the closed loop is unstable, the book
    linear between its points: a tracked sweep and bisection
    (:func:`fem.critical.critical_parameter`; the drift's two poles at the origin
    exempt), its branch by the open-loop pole nearest the crossing."""
    lo, hi = float(book.points[0]), float(book.points[-1])

    def evaluate(at: np.ndarray) -> np.ndarray:
        m, parts = book.loop_parts(np.asarray(at, dtype=float))
        return torch.linalg.eigvals(closed_loop(m, parts.feedback())).numpy()

    if hi == lo:  # one flight point: stable there or not
        values = evaluate(np.array([lo]))[0]
        unstable = values.real > 1e-6 * book.omega1
        if not unstable.any():
            return {book.axis: None, "censored": True, "type": None, "loop_branch": None}
        v = values[unstable][np.argmax(values.real[unstable])]
        return {book.axis: lo, "censored": False, "at_start": True,
                "type": "flutter" if abs(v.imag) > 1e-9 else "divergence",
                "loop_branch": _branch(book, lo, v), "frequency": float(abs(v.imag))}
    c, _ = critical_parameter(evaluate, lo, hi, n_rigid=1, n_grid=n_grid,
                              xtol=1e-6 * (hi - lo))
    if c.censored:
        return {book.axis: None, "censored": True, "type": None, "loop_branch": None}
    m, parts = book.loop_parts(np.array([c.value]))
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()
    v = values[np.argmax(values.real)]
    return {book.axis: c.value, "censored": False, "at_start": c.at_start, "type": c.type,
            "loop_branch": _branch(book, c.value, v), "frequency": c.frequency}


def _branch(book: DataBook, at: float, value: complex) -> str:
    from fem.eigen import sort_by_modulus, state_matrix

    m, parts = book.loop_parts(np.array([at]))
    structure = sort_by_modulus(torch.linalg.eigvals(state_matrix(m)))[0].numpy()
    from fem.flight.loop.locus import _named

    return _label(value, structure, parts.block_poles()[0].numpy(), _named(m, parts))


def book_margins_dict(book: DataBook, points: int | None = None) -> dict:
    """``lvstab margins --json`` of a data book."""
    result = book_margins(book, points)
    if not result.closed_loop_stable[0].any():
        raise InputError("control: the closed loop is unstable at every flight point; "
                         "check the gains and the sensor stations")
    return {"vehicle": book.name, "kind": "databook", "model": "data book",
            "axis": book.axis, **result.as_dict(0),
            "closed_loop_onset": closed_loop_onset(book)}


def book_frequency_rule(book: DataBook, points: int | None = None, rule=(0.10, 0.20)) -> dict:
    """The margins at the worst corner of the frequency-uncertainty rule
    (:func:`fem.flight.studies.margin_studies.rule_table`)."""
    from fem.flight.studies.margin_studies import rule_corners, rule_table

    at = axis_grid(book, points)
    results = [book_margins(book, points, frequency_factors=np.broadcast_to(
        np.asarray(c), (at.size, N_BENDING))) for c in rule_corners(rule)]
    return rule_table(results, at, rule, book.axis)


def book_locus(book: DataBook, gains: np.ndarray, at: float | None = None) -> Locus:
    """The root locus against ``gain_scale`` at one axis value (default: the book's
    only point; a book of several must be told which)."""
    if at is None:
        if book.points.size > 1:
            raise InputError(f"--at: the data book has {book.points.size} flight points; "
                             f"give the {book.axis} ({', '.join(f'{p:g}' for p in book.points)})")
        at = float(book.points[0])
    m, parts = book.loop_parts(np.array([float(at)]))
    scale = float(book.law(1).gain_scale[0])
    return root_locus(m, parts, gains, gain_scale=scale, scale=book.omega1)
