"""Command-line start-up benchmark: wall seconds of fresh processes, medians of runs.

``lvstab --help``, ``lvstab campaign status DIR`` (a finished 48-sample campaign) and
one ``lvstab surrogate predict MODEL --set stiffness_scale=0.95`` (its surrogate),
each timed as a user runs them: a new Python process, the console script, to the
end of its output. The campaign and model are made once in ``--work`` and reused.

Targets (issue 12): help and status < 0.5 s without importing PyTorch, predict < 1 s.
Usage: python benchmarks/cli.py [--json] [--runs N] [--work DIR]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def lvstab(*args: str) -> list[str]:
    return [sys.executable, "-m", "workflows.cli", *args]


def wall(command: list[str], runs: int) -> float:
    """Median wall seconds of ``runs`` fresh processes."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, cwd=ROOT, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def imports_torch(command: list[str]) -> bool:
    """Whether the command imports PyTorch (``python -X importtime``'s log)."""
    out = subprocess.run([command[0], "-X", "importtime", *command[1:]], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return any(line.rstrip().endswith("| torch") for line in out.stderr.splitlines())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--work", type=Path, default=Path(__file__).parent / ".work")
    args = parser.parse_args()
    campaign = args.work / "cli-campaign-48"
    if not (campaign / "manifest.json").is_file():
        args.work.mkdir(parents=True, exist_ok=True)
        subprocess.run(lvstab("campaign", "run", "--out", str(campaign), "--samples", "48",
                              "--no-progress"), cwd=ROOT, check=True, capture_output=True)
    model = campaign / "surrogate"
    if not (model / "metadata.json").is_file():
        subprocess.run(lvstab("surrogate", "train", str(campaign)), cwd=ROOT, check=True,
                       capture_output=True)
    commands = {"help": lvstab("--help"), "status": lvstab("campaign", "status", str(campaign)),
                "predict": lvstab("surrogate", "predict", str(model), "--set",
                                  "stiffness_scale=0.95")}
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    result = {f"{name}_seconds": wall(command, args.runs) for name, command in commands.items()}
    result.update({f"{name}_imports_torch": imports_torch(command)
                   for name, command in commands.items()})
    result["runs"] = args.runs
    if args.json:
        print(json.dumps(result))
        return
    print(f"fresh processes, median of {args.runs}")
    print(f"{'command':<46} {'seconds':>8}  {'torch':>5}  target")
    for name, target in (("help", "< 0.5 s"), ("status", "< 0.5 s"), ("predict", "< 1 s")):
        print(f"{' '.join(commands[name][3:])[:46]:<46} {result[name + '_seconds']:>8.3f}  "
              f"{'yes' if result[name + '_imports_torch'] else 'no':>5}  {target}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
