"""Surrogate benchmark, one run: the neural ensemble against a Gaussian process and a
quadratic response surface on three campaigns.

Each campaign trains on 1000 FE runs (LHS, seed 2026) and is tested on a separate
campaign (256 runs, seed 99), never seen in training:

- ``default``: the spec's section 10 campaign (5 inputs);
- ``wide``: every one of the five uniform within +-30 % of nominal (5 inputs);
- ``field``: the five, the second stage's stiffness and the payload bay's mass (two
  segment-level paths, scaled normals of 8 % and 10 %) and a lognormal stiffness
  field (std 0.05, exponential, correlation length 20 m: 9 Karhunen-Loeve
  coefficients), 16 inputs.

The GP (anisotropic Matern 5/2, maximum likelihood) and the quadratic surface are
fitted to every observed run of the training campaign (the ensemble keeps 15 % of
them for its own held-out split and 15 % for validation), and all three are scored
on the separate campaign. Speed: batched prediction rows per second on one core, and
one query, timed in a fresh process that loads the trained default model.

Training time: ``train_seconds`` (the ensemble), ``baseline_seconds`` (the GP and the
quadratic surface) and ``train_wall_seconds`` (the whole ``train_campaign``, reading the
campaign and saving the model included), with ``--threads`` PyTorch threads set by the
caller (default every core; training itself runs on one, ``lvstab.threads.
one_thread``). The default campaign is trained once more with a neighbour at work: a
process multiplying 512 x 512 matrices in a loop on one BLAS thread, started before and
stopped after (``neighbour`` in the JSON: the same three times and their ratio to the
idle run's).

Targets: on every campaign the ensemble's RMSE at or below the GP's and the
quadratic surface's, 95 % interval coverage 90..98 %; on the default campaign
training <= 20 s and the whole of it <= 60 s (2 cores); default RMSE <= 0.002 Mach,
R^2 >= 0.999; wide RMSE <= 0.01; >= 10^6 rows/s; one query < 1 ms.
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
import torch

from fem.flight.ascent.parameters import nominal_values
from lvstab.schema import validate
from surrogates.model import OnsetSurrogate
from workflows.campaigns.config import DEFAULT, CampaignConfig
from workflows.campaigns.lifecycle import open_campaign, run
from workflows.studies.surrogate_jobs import evaluate_on, train_campaign

NOMINAL = nominal_values(7.0e6)


def campaign(work: Path, name: str, data: dict):
    path = work / name
    if not (path / "manifest.json").is_file():
        run(validate(CampaignConfig, data), path, progress=False)
    c = open_campaign(path)
    if c.missing():
        raise SystemExit(f"{path} is incomplete: lvstab campaign resume {path}")
    return path


def config(samples: int, seed: int, kind: str = "default") -> dict:
    data = json.loads(json.dumps(DEFAULT))
    data["design"] = {"method": "lhs", "samples": samples, "seed": seed}
    if kind == "wide":
        data["parameters"] = {k: {"dist": "uniform", "low": 0.7 * v, "high": 1.3 * v}
                              for k, v in NOMINAL.items()}
    if kind == "field":
        data["parameters"]["segments/stage 2/E_over_rho"] = {
            "dist": "normal", "mean": 1.0, "std": 0.08, "scale": True}
        data["parameters"]["segments/payload bay/mass_per_length"] = {
            "dist": "normal", "mean": 1.0, "std": 0.1, "scale": True}
        data["fields"] = {"stiffness": {"std": 0.05, "correlation_length": 20.0,
                                        "kernel": "exponential"}}
    return data


def baselines(train_dir: Path, test_dir: Path, domain) -> dict[str, float]:
    """RMSE of the GP and the quadratic surface fitted to every observed run of the
    training campaign, on the separate campaign's observed runs."""
    from surrogates.baselines import QuadraticSurface, gaussian_process

    def observed(path: Path) -> tuple[np.ndarray, np.ndarray]:
        r = open_campaign(path).results()
        r = r[(r["status"] == "ok") & ~r["censored"]]
        return domain.standardise(r[list(domain.names)].to_numpy(float)), \
            r["onset_mach"].to_numpy(float)

    z, y = observed(train_dir)
    zt, yt = observed(test_dir)
    rmse = lambda pred: float(np.sqrt(np.mean((pred - yt) ** 2)))  # noqa: E731
    return {"rmse_gp": rmse(gaussian_process(z, y).predict(zt)),
            "rmse_quadratic": rmse(QuadraticSurface().fit(z, y).predict(zt))}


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


NEIGHBOUR = ("import numpy as np\n"
             "a = np.random.default_rng(0).standard_normal((512, 512))\n"
             "while True:\n    a = np.tanh(a @ a)\n")


def with_neighbour(func):
    """``func()`` while another process keeps one core busy (NumPy matrix products on
    one BLAS thread)."""
    import subprocess
    import sys

    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    busy = subprocess.Popen([sys.executable, "-c", NEIGHBOUR], env=env)
    try:
        time.sleep(1.0)  # at work before we start
        return func()
    finally:
        busy.kill()
        busy.wait()


def _same_weights(a: Path, b: Path) -> bool:
    """Whether two saved models' weights are equal bit for bit."""
    return OnsetSurrogate.load(a).metadata["weights_sha256"] == \
        OnsetSurrogate.load(b).metadata["weights_sha256"]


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
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                        help="PyTorch threads for training (default: every core)")
    args = parser.parse_args()
    if args.speed_only:
        print(json.dumps(speed(OnsetSurrogate.load(args.speed_only))))
        return
    args.work.mkdir(parents=True, exist_ok=True)
    out, campaigns, neighbour = {}, {}, {}
    for kind in ("default", "wide", "field"):
        train_dir = campaign(args.work, f"{kind}-{args.train}", config(args.train, 2026, kind))
        test_dir = campaign(args.work, f"{kind}-test-256", config(256, 99, kind))
        torch.set_num_threads(args.threads)  # training on every core, as `surrogate train`
        start = time.perf_counter()
        report, path = train_campaign(train_dir, args.work / f"model-{kind}", test=test_dir)
        wall = time.perf_counter() - start
        if kind == "default":
            def again(train_dir=train_dir):
                start = time.perf_counter()
                rep, _ = train_campaign(train_dir, args.work / "model-default-neighbour")
                return rep, time.perf_counter() - start
            busy, busy_wall = with_neighbour(again)
            neighbour = {"train_seconds": busy.train_seconds,
                         "baseline_seconds": busy.baseline_seconds,
                         "train_wall_seconds": busy_wall,
                         "wall_ratio": busy_wall / wall,
                         "same_model": _same_weights(path, args.work / "model-default-neighbour")}
        torch.set_num_threads(1)
        model = OnsetSurrogate.load(path)
        separate = evaluate_on(model, open_campaign(test_dir)).as_dict()
        held_out = report.test.as_dict()
        base = baselines(train_dir, test_dir, model.domain)
        campaigns[kind] = {"rmse": separate["rmse"], **base,
                           "coverage95": separate["coverage95"], "r2": separate["r2"],
                           "n_inputs": len(model.names),
                           "hidden": model.metadata["settings"]["hidden"],
                           "train_seconds": report.train_seconds,
                           "baseline_seconds": report.baseline_seconds,
                           "train_wall_seconds": wall}
        out[kind] = {"separate_test": separate, "held_out_split": {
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
              "threads": args.threads, "neighbour": neighbour,
              "rmse": d["rmse"], "r2": d["r2"], "coverage95": d["coverage95"],
              "rmse_quadratic": out["default"]["rmse_quadratic"],
              "rmse_gp": out["default"]["rmse_gp"], "wide_rmse": w["rmse"],
              "campaigns": campaigns, "detail": out}
    if args.json:
        print(json.dumps(result))
        return
    print(f"trained on {args.train} FE runs; tested on a separate 256-run campaign")
    print(f"{'campaign':<10} {'inputs':>6} {'RMSE':>10} {'RMSE GP':>10} {'RMSE quad':>10} "
          f"{'coverage':>9} {'width':>6} {'train s':>8} {'base s':>7} {'wall s':>7}  "
          "target: RMSE <= GP and quadratic, 0.90..0.98; default train <= 20 s, wall <= 60 s")
    for kind, c in campaigns.items():
        print(f"{kind:<10} {c['n_inputs']:>6} {c['rmse']:>10.3e} {c['rmse_gp']:>10.3e} "
              f"{c['rmse_quadratic']:>10.3e} {c['coverage95']:>9.3f} {c['hidden']:>6} "
              f"{c['train_seconds']:>8.1f} {c['baseline_seconds']:>7.1f} "
              f"{c['train_wall_seconds']:>7.1f}")
    print(f"default again, a neighbour at work: train {neighbour['train_seconds']:.1f} s, "
          f"baselines {neighbour['baseline_seconds']:.1f} s, wall "
          f"{neighbour['train_wall_seconds']:.1f} s: {neighbour['wall_ratio']:.2f}x the idle "
          f"run (target <= 1.5x); the same model: {neighbour['same_model']}")
    rows = [("default R^2", d["r2"], ">= 0.999"),
            ("default RMSE (Mach)", d["rmse"], "<= 0.002"),
            ("wide campaign RMSE (Mach)", w["rmse"], "<= 0.01"),
            ("rows per second, one core", rows_per_second, ">= 1e6"),
            ("one query (ms)", single_ms, "< 1")]
    for label, value, target in rows:
        print(f"{label:<44} {value:>14.6g}  {target}")
    print(json.dumps({k: v for k, v in result.items() if k != "detail"}))


if __name__ == "__main__":
    main()
