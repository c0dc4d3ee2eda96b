"""A campaign file the command line must refuse: one line, exit code 2, nothing written."""

import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).parents[2]


def assert_refused(tmp_path: Path, data: dict, message: str) -> None:
    """``lvstab campaign run`` of ``data`` exits 2 with one stderr line containing
    ``message`` and creates no directory."""
    config = tmp_path / "bad.yaml"
    config.write_text(yaml.safe_dump(data))
    out = subprocess.run([sys.executable, "-m", "workflows.cli", "campaign", "run", str(config),
                          "--out", str(tmp_path / "never")], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], out.stderr
    assert not (tmp_path / "never").exists()
