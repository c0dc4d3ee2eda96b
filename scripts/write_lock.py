"""Write requirements.lock from an environment the suite has just passed in.

    python scripts/write_lock.py .venv-latest/bin/python

``make lock`` runs it after ``make test-latest``: the exact versions (``pip freeze``)
of the newest releases that ``pyproject.toml`` allows, with which the whole default
suite passed. ``make test`` and ``make demo`` install from the lock, so a release
published tomorrow cannot break them; torch stays on its own pinned line in the
Makefile (its CPU build), and lvstab itself is installed editable on top.
"""

import datetime
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = ("torch==",)  # the Makefile's own pinned line: torch==2.13.0, the CPU build


def main(python: str) -> None:
    frozen = subprocess.run([python, "-m", "pip", "freeze", "--all", "--exclude-editable"],
                            check=True, capture_output=True, text=True).stdout.splitlines()
    pins = sorted((line for line in frozen if "==" in line and not line.startswith("-e")
                   and not line.lower().startswith(SKIP)), key=str.lower)
    version = subprocess.run([python, "-c", "import platform; print(platform.python_version())"],
                             check=True, capture_output=True, text=True).stdout.strip()
    head = [f"# The exact versions the suite passed with ({datetime.date.today()}, Python "
            f"{version}, {platform.machine()}).",
            "# make test and make demo install these; refresh on purpose with `make lock`",
            "# (a fresh environment with the newest releases, the suite run in it, then this).",
            "# torch==2.13.0 (CPU build) is installed by the Makefile's own line."]
    out = ROOT / "requirements.lock"
    tmp = out.with_suffix(".lock.tmp")
    tmp.write_text("\n".join(head + pins) + "\n")
    tmp.replace(out)
    print(f"{out.name}: {len(pins)} packages")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else sys.executable)
