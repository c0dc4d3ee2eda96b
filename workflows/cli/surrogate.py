"""The onset surrogate: ``surrogate train|predict|refine|reliability|sobol``
(docs/surrogate.md)."""

import argparse
import sys

from lvstab.errors import InputError
from workflows.cli.options import (
    MAX_SURROGATE_SAMPLES,
    bounded,
    cluster_kwargs,
    cluster_options,
    json_option,
    parse_set,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser("surrogate", help="the neural surrogate of the onset Mach")
    ssub = p.add_subparsers(dest="surrogate_command", required=True)
    p = ssub.add_parser("train", help="train on a campaign; print test metrics")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--out", metavar="MODEL", help="model directory (default DIR/surrogate)")
    p.add_argument("--test", metavar="DIR2", help="also test on another campaign")
    p.add_argument("--target", default="onset_mach", metavar="NAME",
                   help="the recorded output to learn (default onset_mach; e.g. a controlled "
                        "vehicle's rigid_phase_margin_deg, docs/control.md); model "
                        "directory DIR/surrogate-NAME")
    json_option(p)
    p.set_defaults(func=train)
    p = ssub.add_parser("predict", help="onset Mach for given parameters (left out: nominal)")
    p.add_argument("model", help="model directory")
    p.add_argument("--set", action="append", metavar="NAME=VALUE")
    p.add_argument("--input", metavar="FILE.csv|.parquet")
    p.add_argument("--output", metavar="FILE.csv|.parquet")
    json_option(p)
    p.set_defaults(func=predict)
    p = ssub.add_parser("refine", help="active learning: FE runs where it is unsure")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--model", metavar="MODEL")
    p.add_argument("--budget", type=bounded(1, 100_000), required=True, metavar="N")
    cluster_options(p)
    json_option(p)
    p.set_defaults(func=refine)
    p = ssub.add_parser("reliability",
                        help="failure probability from 10^6 surrogate samples, verified by FE")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--model", metavar="MODEL")
    p.add_argument("--samples", type=bounded(1000, MAX_SURROGATE_SAMPLES), default=10**6)
    p.add_argument("--verify", type=bounded(1, 10_000), default=256,
                   help="FE runs in the band")
    cluster_options(p)
    json_option(p)
    p.set_defaults(func=reliability)
    p = ssub.add_parser("sobol", help="first and total order Sobol indices (SALib)")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--model", metavar="MODEL")
    p.add_argument("--samples", type=bounded(64, 2**20), default=8192)
    json_option(p)
    p.set_defaults(func=sobol)


def train(args: argparse.Namespace) -> None:
    from workflows.studies.surrogate_jobs import train_campaign

    report, path = train_campaign(args.dir, args.out, test=args.test, target=args.target)
    result = {**report.test.as_dict(), "rmse_quadratic": report.rmse_quadratic,
              "rmse_gp": report.rmse_gp, "splits": report.splits, "model": str(path),
              "train_seconds": report.train_seconds, "baseline_seconds": report.baseline_seconds}
    if report.separate_test is not None:
        result["separate_test"] = report.separate_test.as_dict()
    if args.json:
        print_json(result)
        return
    split = report.splits
    print(f"model: {path}  (trained on {split['train']} runs, validated on "
          f"{split['validation']}, tested on {split['test']})")
    rows = [("RMSE", "rmse"), ("MAE", "mae"), ("R^2", "r2"), ("max error", "max_error"),
            ("95 % interval coverage", "coverage95"),
            ("RMSE, quadratic response surface", "rmse_quadratic"),
            ("RMSE, Gaussian process", "rmse_gp"),
            ("seconds: ensemble", "train_seconds"), ("seconds: baselines", "baseline_seconds")]
    for label, key in rows:
        print(f"  {label:<34} {result[key]:.6g}")
    if report.separate_test is not None:
        t = report.separate_test
        print(f"  separate campaign ({t.n} runs): RMSE {t.rmse:.6g}, R^2 {t.r2:.6g}, "
              f"coverage {t.coverage95:.3f}")


def predict(args: argparse.Namespace) -> None:
    """One query in a fraction of a second: the model's weights are evaluated with NumPy,
    and without files no pandas is imported."""
    from surrogates.model import OnsetSurrogate

    model = OnsetSurrogate.load(args.model)
    if (args.input is None) == (not args.set):
        raise InputError("surrogate predict: give either --set NAME=VALUE ... or --input FILE")
    if args.input is not None:
        inputs = _read_table(args.input)
        result = model.predict(inputs)
    else:
        inputs = parse_set(args.set, model.names, positive=False)
        result = model.predict(inputs, fill=True)
    if result.filled:
        print(f"surrogate predict: nominal (mean) values for {', '.join(result.filled)}",
              file=sys.stderr)
    columns = result.columns()
    if args.output is not None:
        import pandas as pd

        frame = pd.DataFrame(inputs).reset_index(drop=True)
        _write_table(pd.concat([frame, result.frame()], axis=1), args.output)
        print(f"{len(result.mean)} predictions -> {args.output}")
        return
    records = [{k: (bool(v[i]) if k == "out_of_domain" else float(v[i]))
                for k, v in columns.items()} for i in range(len(result.mean))]
    if args.json:
        for r in records:
            r["filled"] = list(result.filled)
        print_json(records)
        return
    print("  ".join(f"{k:>13}" for k in columns))
    for r in records:
        print("  ".join(f"{v!s:>13}" if isinstance(v, bool) else f"{v:>13.6f}"
                        for v in r.values()))


def _read_table(path: str):
    import pandas as pd

    if not path.endswith((".csv", ".parquet")):
        raise InputError(f"--input: expected a .csv or .parquet file, got {path!r}")
    try:
        return pd.read_csv(path) if path.endswith(".csv") else pd.read_parquet(path)
    except FileNotFoundError:
        raise InputError(f"--input: no such file {path!r}") from None


def _write_table(frame, path: str) -> None:
    from lvstab.storage import atomic_path

    if not path.endswith((".csv", ".parquet")):
        raise InputError(f"--output: expected a .csv or .parquet file, got {path!r}")
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False) if path.endswith(".csv") else frame.to_parquet(tmp)


def refine(args: argparse.Namespace) -> None:
    from workflows.campaigns.cluster import dask_client
    from workflows.studies.surrogate_jobs import refine as refine_round

    with dask_client(**cluster_kwargs(args)) as client:
        result = refine_round(args.dir, args.budget, client, model=args.model).as_dict()
    if args.json:
        print_json(result)
        return
    print(f"round {result['round']}: {result['added_runs']} FE runs added "
          f"({result['runs_total']} in all)")
    for label in ("before", "after"):
        r = result[label]
        print(f"  {label:<7} P(onset < M_req) from the surrogate {r['p_surrogate']:.5f}, "
              f"interval {r['p_failure_ci'][0]:.5f} .. {r['p_failure_ci'][1]:.5f} "
              f"(uncertain band {r['band']:.5f})")
    print(f"  test RMSE {result['test']['rmse']:.6g}, coverage {result['test']['coverage95']:.3f}")


def reliability(args: argparse.Namespace) -> None:
    from workflows.campaigns.cluster import dask_client
    from workflows.studies.surrogate_jobs import reliability as verified

    with dask_client(**cluster_kwargs(args)) as client:
        r = verified(args.dir, client, model=args.model, n=args.samples,
                     max_verify=args.verify).as_dict()
    if args.json:
        print_json(r)
        return
    mc = r["plain_monte_carlo"]
    print(f"P(onset < {r['m_req']:g}):")
    print(f"  plain Monte Carlo ({mc['n']} FE runs)        {mc['p_failure']:.5f}  "
          f"[{mc['p_failure_ci'][0]:.5f}, {mc['p_failure_ci'][1]:.5f}]")
    print(f"  surrogate, {r['n']:.0e} samples, {r['verified']} band samples verified by FE "
          f"{r['p_failure']:.5f}  [{r['p_failure_ci'][0]:.5f}, {r['p_failure_ci'][1]:.5f}]")


def sobol(args: argparse.Namespace) -> None:
    from surrogates.model import OnsetSurrogate
    from uq.sensitivity import sobol_indices
    from workflows.campaigns.directory import open_campaign
    from workflows.campaigns.seeds import stream

    campaign = open_campaign(args.dir)
    model = OnsetSurrogate.load(args.model or f"{args.dir}/surrogate")
    result = sobol_indices(model, campaign.config.space, n=args.samples,
                           seed=stream(campaign.config.design.seed, "sobol")).as_dict()
    if args.json:
        print_json(result)
        return
    print(f"{'parameter':<20} {'first order':>20} {'total order':>20}")
    for name, s in result.items():
        print(f"{name:<20} {s['S1']:>11.4f} +- {s['S1_conf']:.4f} {s['ST']:>11.4f} +- "
              f"{s['ST_conf']:.4f}")
