"""The ``lvstab`` command: a thin layer over the library API.

Each subcommand parses its arguments, calls one library function and prints a table
or, with ``--json``, one JSON document. Any :class:`fem.errors.LvstabError` becomes a
one-line message on standard error and exit code 2.
"""

import argparse
import json
import sys
from collections.abc import Callable, Sequence

import numpy as np

from fem.errors import InputError, LvstabError

EXIT_INPUT = 2


def parse_range(text: str) -> tuple[float, float]:
    """``"A:B"`` with finite ``A < B``."""
    parts = text.split(":")
    try:
        lo, hi = (float(v) for v in parts)
    except ValueError:
        raise InputError(f"--range: expected A:B with numbers A < B, got {text!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise InputError(f"--range: expected A:B with numbers A < B, got {text!r}")
    return lo, hi


def _print_json(data: object) -> None:
    print(json.dumps(data, indent=2))


def cmd_eig(args: argparse.Namespace) -> None:
    from fem.case import Case

    case = Case.load(args.case)
    values = case.eigenvalues()
    if args.json:
        _print_json({"eigenvalues": [[float(v.real), float(v.imag)] for v in values],
                     "nondimensional": case.spec.output.nondimensional})
        return
    unit = "lambda*" if case.spec.output.nondimensional else "lambda (1/s)"
    print(f"{'#':>4}  {'Re ' + unit:>22}  {'Im ' + unit:>22}")
    for i, v in enumerate(values[: args.count]):
        print(f"{i + 1:>4}  {v.real:>22.10g}  {v.imag:>22.10g}")
    if values.size > args.count:
        print(f"({values.size - args.count} more; --count N or --json for all)")


def cmd_critical(args: argparse.Namespace) -> None:
    from fem.case import Case
    from fem.stability import critical_parameter

    lo, hi = parse_range(args.range)
    case = Case.load(args.case)
    crit, _ = critical_parameter(case.evaluator(args.vary), lo, hi, n_rigid=case.mesh.n_rigid)
    result = {"critical": crit.value, "type": crit.type, "frequency": crit.frequency,
              "branch": crit.branch, "censored": crit.censored}
    if args.json:
        _print_json(result)
        return
    if crit.censored:
        print(f"no elastic instability for {args.vary} in {lo:g}..{hi:g} (censored at {hi:g})")
    else:
        print(f"critical {args.vary}: {crit.value:.8g}  ({crit.type}, branch {crit.branch}, "
              f"frequency {crit.frequency:.6g})")


def cmd_validate(args: argparse.Namespace) -> int:
    from fem.validation import run_all

    results = run_all()
    if args.json:
        _print_json({"cases": [r.as_dict() for r in results]})
    else:
        print(format_validation(results, markdown=getattr(args, "markdown", False)))
    return 0 if all(r.passed for r in results) else 1


def format_validation(results: Sequence, *, markdown: bool = False) -> str:
    """The validation table as fixed-width text, or as a Markdown table."""
    if markdown:
        lines = ["| case | reference | computed | rel. error | pass |", "|---|---|---|---|---|"]
        lines += [f"| {r.name} | {r.reference:.10g} | {r.computed:.10g} | {r.rel_error:.2e} | "
                  f"{'yes' if r.passed else 'NO'} |" for r in results]
        return "\n".join(lines)
    lines = [f"{'case':<40} {'reference':>14} {'computed':>14} {'rel. error':>11}  pass"]
    for r in results:
        lines.append(f"{r.name:<40} {r.reference:>14.8g} {r.computed:>14.8g} "
                     f"{r.rel_error:>11.2e}  {'yes' if r.passed else 'NO'}")
    return "\n".join(lines)


def cmd_demo(args: argparse.Namespace) -> int:
    print("lvstab demo: validation suite of the finite element core")
    return cmd_validate(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lvstab", description="Probabilistic stability analysis of flexible launch vehicles")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("eig", help="state-space eigenvalues of a case file, by modulus")
    p.add_argument("case", help="case YAML file (docs/case-format.md)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--count", type=int, default=20, help="rows to print (table only)")
    p.set_defaults(func=cmd_eig)

    p = sub.add_parser("critical", help="critical load multiplier or speed of a case file")
    p.add_argument("case", help="case YAML file (docs/case-format.md)")
    p.add_argument("--vary", choices=("load", "speed"), required=True)
    p.add_argument("--range", required=True, metavar="A:B")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_critical)

    p = sub.add_parser("validate", help="run the validation suite (docs/validation.md)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("demo", help="the main job on the built-in defaults")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int | None] = args.func
    try:
        return int(func(args) or 0)
    except LvstabError as exc:
        print(f"lvstab: error: {exc}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())
