"""NASA CR-826's flight-control cases computed by lvstab (docs/validation.md, "Flight
control"): the rigid loop of Table 1 with its gust response (Eqs. 64-66), the bending
loop of Eq. (106) in cases A-D (Figs. 29-32). What the book prints is in
``docs/examples/cr826-readings.yaml``; this module computes lvstab's side from the
example vehicle files only (tests/fem/test_cr826.py compares the two,
``scripts/cr826_table.py`` prints them side by side)."""

from pathlib import Path

import numpy as np

from fem.flight.databook.plant import DataBook, load_book
from fem.flight.databook.studies import book_locus, book_margins
from fem.flight.loop.responses import sensitivity_step

EXAMPLES = Path(__file__).resolve().parents[3] / "docs" / "examples"
GAINS = np.geomspace(0.05, 20.0, 600)


def example(name: str, values: dict | None = None) -> DataBook:
    """``docs/examples/cr826-<name>.yaml`` (``values``: ``--set`` paths)."""
    return load_book(EXAMPLES / f"cr826-{name}.yaml", values)


def table1() -> dict:
    """The Table 1 loop: closed-loop poles, the rigid pair's ``a``, ``b`` (Eq. 65), the
    gust response of Eq. (65) rebuilt from lvstab's pair and the exact one of ``S``."""
    import scipy.signal

    book = example("table1")
    m, parts = book.loop_parts(book.points)
    values = np.linalg.eigvals(_closed(m, parts))
    values = values[np.abs(values) > 1e-9]  # the drift's two poles at the origin
    real = values[np.abs(values.imag) < 1e-9].real
    pair = values[values.imag > 1e-9][0]
    a, b = -pair.real, pair.imag
    mu_alpha = float(book.table["mu_alpha"][0])
    t = np.linspace(0.0, 6.0, 6001)
    _, y = scipy.signal.step(([1.0, 0.0, -mu_alpha], [1.0, 2 * a, a * a + b * b]), T=t)
    j = int(np.argmin(y))
    exact = sensitivity_step(m, parts, t)
    return {"real_pole": float(real.min()), "quadratic": [2 * a, a * a + b * b], "a": a,
            "b": b, "c": -mu_alpha, "peak": float(y[j]), "peak_time": float(t[j]),
            "final": float(y[-1]), "overshoot": float(y[j] / y[-1] - 1), "exact": exact}


def _closed(m, parts) -> np.ndarray:
    from fem.feedback import closed_loop

    return closed_loop(m, parts.feedback())[0].numpy()


def bending_zeros(book: DataBook) -> np.ndarray:
    """The zeros of the first mode's pole-zero pair in the rate gyro's reading (Eq. 106's
    ``s^2 + 2 zeta_k omega_k s + omega_k^2``), from the plant's readings: the roots of
    ``mu_c (s^2 + 2 zeta omega s + omega^2) + c (s^2 - mu_alpha)`` with ``c`` the mode's
    gimbal-to-gyro gain."""
    n = book.numbers(book.points[:1])
    r = book.readings(n)
    G, S = r.G[0, :, 0].numpy(), r.sensors[0, 1].numpy()
    mu_c, c = -G[1] * S[1], -G[2] * S[2]
    w, z, mu_alpha = n["frequency"][0, 0], n["damping"][0, 0], n["mu_alpha"][0]
    return np.roots([mu_c + c, mu_c * 2 * z * w, mu_c * w * w - c * mu_alpha])


def gain_factor(book: DataBook, mode: int = 0) -> float:
    """``A = 1 + c / mu_c`` of a mode at the rate gyro (CR-826's ``A^(i)``) from the
    plant's readings at the book's first point."""
    r = book.readings(book.numbers(book.points[:1]))
    G, S = r.G[0, :, 0].numpy(), r.sensors[0, 1].numpy()
    return float(1 + (G[2 + mode] * S[2 + mode]) / (G[1] * S[1]))


def case(name: str, values: dict | None = None, marks: dict | None = None) -> dict:
    """Case ``name`` (a-d): the locus's axis crossings, the poles of each branch at the
    ``marks`` (``{branch: [gains]}``: the figure's labels), the verdict at the book's
    ``K_A = 1.8`` and the margins there."""
    book = example(f"case-{name}", values)
    gains = np.unique(np.concatenate([GAINS] + [np.asarray(list(g), float)
                                                for g in (marks or {}).values()]))
    locus = book_locus(book, gains)
    points = {}
    for branch, labelled in (marks or {}).items():
        points[branch] = {}
        for g in labelled:
            i = int(np.argmin(np.abs(locus.gains - float(g))))
            cols = [j for j, lab in enumerate(locus.labels)
                    if lab == branch and locus.poles[i, j].imag > 0.05]
            if len(cols) != 1:
                raise ValueError(f"case {name}: {len(cols)} {branch} branches above the "
                                 f"real axis at gain {g}")
            v = locus.poles[i, cols[0]]
            points[branch][float(g)] = [float(v.real), float(v.imag)]
    margins = book_margins(book).as_dict(0)
    stable = bool(margins["closed_loop_stable"][0])
    return {"crossings": locus.crossings, "points": points, "stable": stable,
            "zeros": bending_zeros(book), "A": gain_factor(book),
            "margins": margins, "stable_gains": locus.as_dict()["stable_gains"]}
