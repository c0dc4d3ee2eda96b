"""Surrogate benchmark (issue 5 targets), one run.

Accuracy: trained on the default campaign (spec section 10, 1000 FE runs, seed
2026) and tested on a separate campaign (256 runs, seed 99); the quadratic response
surface and the Gaussian process are fitted to the same training runs. The wide
campaign has all five parameters uniform within +-30 % of nominal, with the same
budget. Speed: batched prediction rows per second on one core, and one query, timed
in a fresh process that loads the trained model.

Targets: RMSE <= 0.002 Mach, R^2 >= 0.999, no worse than the quadratic surface,
within 1.5x of the GP; 95 % interval coverage 90..98 %; wide campaign RMSE <= 0.01;
>= 10^6 rows/s; one query < 1 ms.
Usage: python benchmarks/surrogate.py [--json] [--train N] [--work DIR]
(FE campaigns are kept in --work, default benchmarks/.work, and reused.)
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from fem.flight.parameters import nominal_values
from lvstab.schema import validate
from surrogates.model import OnsetSurrogate
from workflows.campaign import open_campaign, run
from workflows.config import DEFAULT, CampaignConfig
from workflows.surrogate_jobs import evaluate_on, train_campaign

NOMINAL = nominal_values(7.0e6)


def campaign(work: Path, name: str, data: dict):
    path = work / name
    if not (path / "manifest.json").is_file():
        run(validate(CampaignConfig, data), path, progress=False)
    c = open_campaign(path)
    if c.missing():
        raise SystemExit(f"{path} is incomplete: lvstab campaign resume {path}")
    return path


def config(samples: int, seed: int, wide: bool = False) -> dict:
    data = json.loads(json.dumps(DEFAULT))
    data["design"] = {"method": "lhs", "samples": samples, "seed": seed}
    if wide:
        data["parameters"] = {k: {"dist": "uniform", "low": 0.7 * v, "high": 1.3 * v}
                              for k, v in NOMINAL.items()}
    return data


def speed(model: OnsetSurrogate) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    frame = pd.DataFrame({k: v * (1 + 0.05 * rng.standard_normal(10**6)) for k, v in
                          NOMINAL.items()})
    model.predict(frame.head(1000))
    best = min(_time(lambda: model.predict(frame)) for _ in range(3))
    one = frame.head(1)
    model.predict(one)
    single = min(_time(lambda: model.predict(one)) for _ in range(200))
    return len(frame) / best, single * 1e3


def _time(f) -> float:
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--speed-only", metavar="MODEL", help=argparse.SUPPRESS)
    parser.add_argument("--train", type=int, default=1000)
    parser.add_argument("--work", type=Path, default=Path(__file__).parent / ".work")
    args = parser.parse_args()
    if args.speed_only:
        print(json.dumps(speed(OnsetSurrogate.load(args.speed_only))))
        return
    args.work.mkdir(parents=True, exist_ok=True)
    default = campaign(args.work, f"default-{args.train}", config(args.train, 2026))
    test = campaign(args.work, "default-test-256", config(256, 99))
    wide = campaign(args.work, f"wide-{args.train}", config(args.train, 2026, wide=True))
    wide_test = campaign(args.work, "wide-test-256", config(256, 99, wide=True))
    out = {}
    for name, train_dir, test_dir in (("default", default, test), ("wide", wide, wide_test)):
        report, path = train_campaign(train_dir, args.work / f"model-{name}", test=test_dir)
        separate = evaluate_on(OnsetSurrogate.load(path), open_campaign(test_dir)).as_dict()
        held_out = report.test.as_dict()
        # the baselines on the separate campaign, fitted to the same training runs
        out[name] = {"separate_test": separate, "held_out_split": {
            k: held_out[k] for k in ("rmse", "r2", "coverage95")},
            "rmse_quadratic": report.rmse_quadratic, "rmse_gp": report.rmse_gp}
    # timed in a fresh process, as a user loads a model and predicts: in this one, after
    # training the ensembles and the GPs, the same prediction runs ~30 % slower
    import subprocess
    import sys
    timing = subprocess.run([sys.executable, __file__, "--speed-only",
                             str(args.work / "model-default")], capture_output=True, text=True,
                            check=True)
    rows_per_second, single_ms = json.loads(timing.stdout.strip().splitlines()[-1])
    d, w = out["default"]["separate_test"], out["wide"]["separate_test"]
    result = {"rows_per_second": rows_per_second, "single_query_ms": single_ms,
              "rmse": d["rmse"], "r2": d["r2"], "coverage95": d["coverage95"],
              "rmse_quadratic": out["default"]["rmse_quadratic"],
              "rmse_gp": out["default"]["rmse_gp"], "wide_rmse": w["rmse"], "detail": out}
    if args.json:
        print(json.dumps(result))
        return
    print(f"trained on {args.train} FE runs; tested on a separate 256-run campaign")
    rows = [("RMSE (Mach)", d["rmse"], "<= 0.002"), ("R^2", d["r2"], ">= 0.999"),
            ("95 % interval coverage", d["coverage95"], "0.90 .. 0.98"),
            ("RMSE quadratic surface (held-out split)", out["default"]["rmse_quadratic"],
             ">= surrogate"),
            ("RMSE Gaussian process (held-out split)", out["default"]["rmse_gp"],
             ">= surrogate / 1.5"),
            ("surrogate RMSE on the same split", out["default"]["held_out_split"]["rmse"], ""),
            ("wide campaign RMSE (Mach)", w["rmse"], "<= 0.01"),
            ("rows per second, one core", rows_per_second, ">= 1e6"),
            ("one query (ms)", single_ms, "< 1")]
    for label, value, target in rows:
        print(f"{label:<44} {value:>14.6g}  {target}")
    print(json.dumps({k: v for k, v in result.items() if k != "detail"}))


if __name__ == "__main__":
    main()
