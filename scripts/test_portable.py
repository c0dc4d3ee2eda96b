"""The numerical tests under other CPU kernels than this machine's own.

    python scripts/test_portable.py [--only NAME] [pytest arguments ...]

A float computed through BLAS, LAPACK or a vectorised loop can differ in its last bits
between CPUs, because each library picks kernels by the CPU it finds. The kernels can
be forced, so one machine can stand in for others:

- ``baseline``: every library on its oldest x86-64 kernels (PyTorch ``default``,
  OpenBLAS ``Prescott``, MKL ``SSE4_2``, NumPy without its X86_V3/V4 dispatch);
- ``avx2``: an AVX2 machine without AVX-512 (PyTorch ``avx2``, OpenBLAS ``Haswell``,
  MKL ``AVX2``, NumPy without X86_V4); only where this CPU has AVX2 and FMA (a kernel
  the CPU lacks would crash, not stand in).

Where the machine sets ``OPENBLAS_CORETYPE`` itself (processors on which older OpenBLAS
builds go wrong), that setting is kept and OpenBLAS is not forced.

Each setting first prints the kernels the libraries then report (PyTorch's capability,
OpenBLAS's core through threadpoolctl, NumPy's dispatch) and stops if one did not take
effect; then it runs the fem, uq and docs tests (the onset kernel's among them).
Exit status: the first failing setting's, else 0.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ["tests/fem", "tests/uq", "tests/test_docs.py"]

SETTINGS = {
    "baseline": {"ATEN_CPU_CAPABILITY": "default", "OPENBLAS_CORETYPE": "Prescott",
                 "MKL_ENABLE_INSTRUCTIONS": "SSE4_2", "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"},
    "avx2": {"ATEN_CPU_CAPABILITY": "avx2", "OPENBLAS_CORETYPE": "Haswell",
             "MKL_ENABLE_INSTRUCTIONS": "AVX2", "NPY_DISABLE_CPU_FEATURES": "X86_V4"},
}
EXPECTED = {"baseline": {"torch": "DEFAULT", "numpy_found": []},
            "avx2": {"torch": "AVX2", "numpy_found": ["X86_V3"]}}

PROBE = """
import json, warnings
warnings.simplefilter("ignore")
import numpy as np, torch
from threadpoolctl import threadpool_info
from numpy._core._multiarray_umath import __cpu_features__
if "X86_V3" not in __cpu_features__:
    raise SystemExit(f"numpy {np.__version__}: no X86_V3 dispatch group (NumPy >= 2.4 has it)")
found = [f for f in ("X86_V3", "X86_V4") if __cpu_features__.get(f)]
blas = [i.get("architecture") for i in threadpool_info() if i["internal_api"] == "openblas"]
print(json.dumps({"torch": torch.backends.cpu.get_cpu_capability(), "numpy_found": found,
                  "openblas": blas}))
"""


def cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    line = next((x for x in text.splitlines() if x.startswith("flags")), "")
    return set(line.split(":", 1)[-1].split())


def settings() -> dict[str, dict[str, str]]:
    """The settings this CPU can stand in for. Where the machine already sets
    ``OPENBLAS_CORETYPE`` (some processors need it: older OpenBLAS builds compute wrong
    results or crash on them), it is kept and only the other libraries are forced."""
    out = {"baseline": dict(SETTINGS["baseline"])}
    if {"avx2", "fma"} <= cpu_flags():
        out["avx2"] = dict(SETTINGS["avx2"])
    if "OPENBLAS_CORETYPE" in os.environ:
        for env in out.values():
            env.pop("OPENBLAS_CORETYPE")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=sorted(SETTINGS))
    args, pytest_args = parser.parse_known_args()
    chosen = settings()
    if args.only:
        if args.only not in chosen:
            print(f"--only: this CPU cannot run the {args.only} setting (needs AVX2 and FMA)")
            return 2
        chosen = {args.only: chosen[args.only]}
    for name, env in chosen.items():
        full = {**os.environ, **env}
        probe = subprocess.run([sys.executable, "-c", PROBE], env=full, capture_output=True,
                               text=True, cwd=ROOT)
        if probe.returncode:
            print(f"{name}: the kernel probe failed:\n{probe.stderr}")
            return probe.returncode
        seen = json.loads(probe.stdout.strip().splitlines()[-1])
        want = EXPECTED[name]
        print(f"== {name}: " + " ".join(f"{k}={v}" for k, v in env.items()))
        print(f"   kernels: PyTorch {seen['torch']}, OpenBLAS {seen['openblas']}, "
              f"NumPy dispatch {seen['numpy_found'] or 'baseline only'}", flush=True)
        if seen["torch"] != want["torch"] or seen["numpy_found"] != want["numpy_found"]:
            print(f"{name}: the forced kernels did not take effect (expected {want})")
            return 1
        run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "2", *TESTS,
                              *pytest_args],
                             env=full, cwd=ROOT)
        if run.returncode:
            return run.returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
