"""The "Flight control" section of docs/validation.md: python docs/flight_control.py
[--out DIR].

NASA CR-826 side by side with lvstab: draws lvstab's root loci of cases A-D over the
axes of the book's Figs. 29-32 with the figures' labelled points (read off the pages:
docs/examples/cr826-readings.yaml) and prints the table (:func:`rows`); and the
default-controlled vehicle against its own data book (:func:`export_rows`). The tests
check that the page quotes what these compute.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import yaml

from fem.flight.databook import cr826

READINGS = yaml.safe_load((cr826.EXAMPLES / "cr826-readings.yaml").read_text())
FIG31_SLOPE = {"flight_points/0/modes/0/slopes/SN400": 0.040}
AXES = {"a": ((-6, 2), (0, 30)), "b": ((-6, 8), (0, 56)), "c": ((-12, 4), (0, 22)),
        "d": ((-8, 4), (0, 46))}


def cases() -> dict:
    out = {}
    for name in "abcd":
        marks = {k: list(v) for k, v in READINGS["cases"][name]["points"].items()}
        out[name] = cr826.case(name, None, marks)
        if name == "c":
            out["c*"] = cr826.case(name, FIG31_SLOPE, marks)
    return out


def _crossing(case: dict, direction: str, branch: str | None = None) -> str:
    found = [c for c in case["crossings"] if c["direction"] == direction
             and (branch is None or c["branch"] == branch)]
    return ", ".join(f"{c['gain']:.3f} ({c['branch']}, {c['frequency']:.1f} rad/s)"
                     for c in found) or "none"


def rows(results: dict | None = None) -> list[tuple[str, str, str]]:
    """``(quantity, CR-826, lvstab)``: the table of docs/validation.md."""
    t = cr826.table1()
    r = READINGS["table1"]
    out = [("Table 1 loop: real closed-loop pole", f"{r['real_pole']}", f"{t['real_pole']:.3f}"),
           ("Table 1 loop: s^2 + 2a s + a^2 + b^2", f"{r['quadratic'][0]}, {r['quadratic'][1]}",
            f"{t['quadratic'][0]:.3f}, {t['quadratic'][1]:.3f}"),
           ("Eq. (65): peak, its time, final value", f"{r['peak']} at {r['peak_time']} s, "
            f"{r['final']}", f"{t['peak']:.3f} at {t['peak_time']:.2f} s, {t['final']:.3f}"),
           ("gust response S = 1/(1+L), exact: final value, overshoot", "(Eq. 64; 25 %)",
            f"{t['exact']['final']:.3f}, {100 * t['exact']['overshoot']:.1f} %")]
    results = results or cases()
    for name, label in (("a", "A (Fig. 29)"), ("b", "B (Fig. 30)"), ("c", "C (Fig. 31)"),
                        ("c*", "C, Fig. 31's slope 0.040"), ("d", "D (Fig. 32)")):
        c = results[name]
        ref = READINGS["cases"][name[0]]
        book_x = ", ".join(f"{x['gain']} ({x['branch']}, {x['frequency']} rad/s)"
                           for x in ref["crossings"]) or "none"
        ours_x = "; ".join(s for s in (_crossing(c, "into_lhp"), _crossing(c, "into_rhp"))
                           if s != "none") or "none"
        out.append((f"case {label}: axis crossings (K_A)",
                    book_x if name != "c*" else "as above", ours_x))
        m = c["margins"]
        gm = [m["rigid_gain_margin_low_db"][0], m["rigid_gain_margin_high_db"][0]]
        gm_text = ", ".join(f"{v:+.2f} dB" for v in gm if v is not None) or "none"
        bend = m["bending"][0]
        pm = (f"{bend['margin'][0]:.1f} deg ({bend['kind'][0]})"
              if bend["margin"][0] is not None else "none")
        verdict = "stable" if c["stable"] else "unstable"
        book = ref["verdict"]
        if "phase_margin" in ref and name != "c*":
            book += f"; PM about {ref['phase_margin']} deg"
        if name in ("c", "d"):
            book += "; GM order of 6 dB"
        ours = f"{verdict}; {gm_text}; {pm}" if c["stable"] else (
            "unstable (bending 1 in the right half plane at every gain)")
        out.append((f"case {label} at K_A = 1.8: verdict; rigid GM; bending margin", book,
                    ours))
        far = [(br, g) for br, pts in ref["points"].items() for g, xy in pts.items()
               if abs(complex(*c["points"][br][float(g)]) - complex(*xy)) > 1.0]
        out.append((f"case {label}: labelled points farther than 1.0/s from lvstab's",
                    f"{sum(len(p) for p in ref['points'].values())} labelled",
                    ", ".join(f"{br} at {g}" for br, g in far) or "none"))
    return out


def export_rows(points: int = 4) -> list[tuple[str, ...]]:
    """``(margin, Mach, the FE route's, its data book's (every term), its data book's
    (the beam's terms), the FE route's (the beam's terms))`` for default-controlled at
    ``points`` states: what a data book cannot hold, measured."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.databook.export import databook_of
    from fem.flight.databook.plant import DataBook
    from fem.flight.databook.spec import databook_spec
    from fem.flight.databook.studies import book_margins
    from fem.flight.definition.vehicle import load_vehicle
    from fem.flight.loop.trajectory_margins import trajectory_margins
    from fem.flight.search.solver import Solver
    from fem.terms import ALL_TERMS

    v = load_vehicle("default-controlled")
    p = Parameters().resolved(v.chamber_pressure).take([0])
    columns = []
    for terms in (v.model.terms(ALL_TERMS), ("M_T", "M_R", "K_E", "C_s")):
        book = databook_of(v, points=points, modes=14, terms=terms)
        mach = np.array([[fp["mach"] for fp in book["flight_points"]]])
        fe = trajectory_margins(Solver(v, "reduced", 16, terms, loop=True), p, mach)
        columns += [fe, book_margins(DataBook(databook_spec(book)))]
    out = []
    names = {"rigid_gain_margin_low_db": "rigid GM, lower (dB)",
             "rigid_phase_margin_deg": "rigid PM (deg)",
             "bending_margin": "bending 1 margin (deg or dB)"}
    for key, label in names.items():
        for j, m in enumerate(mach[0]):
            cells = []
            for c in columns:
                x = c.shaped(key)[0]
                x = x[j, 0] if x.ndim == 2 else x[j]
                cells.append("none" if not np.isfinite(x) else f"{x:.2f}")
            out.append((label, f"{m:.2f}", *cells))
    return out


def plots(out: Path, results: dict) -> list[Path]:
    paths = []
    for name in "abcd":
        fig, ax = plt.subplots(figsize=(5.5, 7))
        for key, style in ((name, "-"), ("c*", "--")) if name == "c" else ((name, "-"),):
            book = cr826.example(f"case-{name}", FIG31_SLOPE if key == "c*" else None)
            locus = cr826.book_locus(book, cr826.GAINS)
            for j, label in enumerate(locus.labels):
                v = locus.poles[:, j]
                if (v.imag < -1e-9).all():
                    continue
                ax.plot(v.real, v.imag, style, lw=1,
                        color="tab:blue" if label.startswith("bending") else
                        "0.3" if label == "rigid" else "tab:green")
        ref = READINGS["cases"][name]
        for branch, pts in ref["points"].items():
            for g, (x, y) in pts.items():
                ax.plot(x, y, "o", mfc="none", color="crimson", ms=6)
                ax.annotate(f"{g:g}", (x, y), textcoords="offset points", xytext=(5, 2),
                            fontsize=7, color="crimson")
                ours = results[name if name != "c" else "c*"]["points"][branch][float(g)]
                ax.plot(*ours, ".", color="k", ms=5)
        ax.axvline(0, color="k", lw=0.8)
        ax.axhline(0, color="k", lw=0.8)
        (x0, x1), (y0, y1) = AXES[name]
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_xlabel("Re (1/s)")
        ax.set_ylabel("Im (rad/s)")
        ax.grid(alpha=0.3)
        note = (" (dashed: sigma = 0.040 at SN400, the figure's)" if name == "c" else "")
        ax.set_title(f"CR-826 case {name.upper()}, Fig. {ref['figure']}: lvstab's loci{note};"
                     "\nred circles the figure's labelled points, black dots lvstab's there",
                     fontsize=8)
        path = out / f"cr826-case-{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths


def main(out: Path) -> tuple[list, list]:
    out.mkdir(parents=True, exist_ok=True)
    results = cases()
    plots(out, results)
    return rows(results), export_rows()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "figures")
    args = parser.parse_args()
    table, export = main(args.out)
    print("| quantity | CR-826 | lvstab |\n|---|---|---|")
    for row in table:
        print("| " + " | ".join(row) + " |")
    print("\n| margin | Mach | FE route | its data book | FE, beam terms | data book, beam "
          "terms |\n|---|---|---|---|---|---|")
    for row in export:
        print("| " + " | ".join(row) + " |")
