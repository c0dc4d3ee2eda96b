"""Case files: ``eig``, ``critical``, ``validate`` (docs/case-format.md)."""

import argparse

from workflows.cli.options import bounded, json_option, pairs, parse_range, print_json


def register(sub) -> None:
    p = sub.add_parser("eig", help="state-space eigenvalues of a case file, by modulus")
    p.add_argument("case", help="case YAML file (docs/case-format.md)")
    json_option(p)
    p.add_argument("--count", type=bounded(1, 100_000), default=20,
                   help="rows to print (table only)")
    p.add_argument("--reduced", type=bounded(1, 1000), default=None, metavar="K",
                   help="solve in the first K undamped stationary modes, with the "
                        "truncation correction and its error estimate")
    p.set_defaults(func=eig)

    p = sub.add_parser("critical", help="critical load multiplier or speed of a case file")
    p.add_argument("case", help="case YAML file (docs/case-format.md)")
    p.add_argument("--vary", choices=("load", "speed"), required=True)
    p.add_argument("--range", required=True, metavar="A:B")
    json_option(p)
    p.set_defaults(func=critical)

    p = sub.add_parser("validate", help="run the validation suite (docs/validation.md)")
    json_option(p)
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.set_defaults(func=validate)


def eig(args: argparse.Namespace) -> None:
    from fem.case import Case

    case = Case.load(args.case)
    if args.reduced is not None:
        return _reduced(case, args)
    values = case.eigenvalues()
    if args.json:
        print_json({"eigenvalues": pairs(values),
                    "nondimensional": case.spec.output.nondimensional})
        return
    unit = "lambda*" if case.spec.output.nondimensional else "lambda (1/s)"
    print(f"{'#':>4}  {'Re ' + unit:>22}  {'Im ' + unit:>22}")
    for i, v in enumerate(values[: args.count]):
        print(f"{i + 1:>4}  {v.real:>22.10g}  {v.imag:>22.10g}")
    _more(values.size, args.count)


def _reduced(case, args: argparse.Namespace) -> None:
    """``eig --reduced K``: plain Galerkin values, corrected values and the estimate."""
    import numpy as np

    solution = case.reduced(args.reduced)
    plain, corrected = solution.values[0].numpy(), solution.corrected[0].numpy()
    error = solution.error[0].numpy()
    if args.json:
        print_json({"eigenvalues": pairs(plain), "corrected": pairs(corrected),
                    "error_estimate": [None if np.isnan(e) else float(e) for e in error],
                    "nondimensional": case.spec.output.nondimensional,
                    "modes": args.reduced})
        return
    unit = "lambda*" if case.spec.output.nondimensional else "lambda (1/s)"
    print(f"first {args.reduced} stationary modes; corrected = plain + leading "
          f"modal-truncation term")
    print(f"{'#':>4}  {'Re ' + unit:>18}  {'Im ' + unit:>18}  {'Re corrected':>18}  "
          f"{'Im corrected':>18}  {'est. rel. error':>15}")
    for i, (v, w, e) in enumerate(zip(plain[: args.count], corrected, error, strict=False)):
        estimate = "-" if np.isnan(e) else f"{e:.2e}"
        print(f"{i + 1:>4}  {v.real:>18.10g}  {v.imag:>18.10g}  {w.real:>18.10g}  "
              f"{w.imag:>18.10g}  {estimate:>15}")
    _more(plain.size, args.count)


def _more(size: int, count: int) -> None:
    if size > count:
        print(f"({size - count} more; --count N or --json for all)")


def critical(args: argparse.Namespace) -> None:
    from fem.case import Case
    from fem.critical import critical_parameter

    lo, hi = parse_range(args.range)
    case = Case.load(args.case)
    crit, _ = critical_parameter(case.evaluator(args.vary), lo, hi, n_rigid=case.mesh.n_rigid)
    if args.json:
        print_json(crit.as_dict())
        return
    if crit.censored:
        print(f"no elastic instability for {args.vary} in {lo:g}..{hi:g} (censored at {hi:g})")
    elif crit.at_start:
        print(f"unstable at the range start: {args.vary} {crit.value:.8g}  ({crit.type}, "
              f"branch {crit.branch}, frequency {crit.frequency:.6g}); lower the range start")
    else:
        print(f"critical {args.vary}: {crit.value:.8g}  ({crit.type}, branch {crit.branch}, "
              f"frequency {crit.frequency:.6g})")


def validate(args: argparse.Namespace) -> int:
    from fem.flight.studies.checks import run_all

    results = run_all()
    if args.json:
        print_json({"cases": [r.as_dict() for r in results]})
    else:
        print(format_validation(results, markdown=args.markdown))
    return 0 if all(r.passed for r in results) else 1


def format_validation(results, *, markdown: bool = False) -> str:
    """The validation table as fixed-width text, or as a Markdown table."""
    def error(r) -> str:  # a bound case compares, it has no relative error
        return "bound" if r.rel_error is None else f"{r.rel_error:.2e}"

    if markdown:
        lines = ["| case | reference | computed | rel. error | pass |", "|---|---|---|---|---|"]
        lines += [f"| {r.name} | {r.reference:.10g} | {r.computed:.10g} | {error(r)} | "
                  f"{'yes' if r.passed else 'NO'} |" for r in results]
        return "\n".join(lines)
    width = max(len(r.name) for r in results)
    lines = [f"{'case':<{width}} {'reference':>14} {'computed':>14} {'rel. error':>11}  pass"]
    for r in results:
        lines.append(f"{r.name:<{width}} {r.reference:>14.8g} {r.computed:>14.8g} "
                     f"{error(r):>11}  {'yes' if r.passed else 'NO'}")
    return "\n".join(lines)
