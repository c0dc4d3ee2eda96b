"""End to end, as a user runs it: the command line parsed, the library called, the
output and exit code as printed. :func:`lvstab` runs it in this process (an
interpreter's imports of torch, pandas and dask take seconds a call); the console entry
itself, as a process, is :func:`lvstab_process`."""

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

SECTION_9 = """\
beam:
  p: 3                                  # element degree, 3..8
  segments:                             # from the nose; any number
    - {length: 1.0, elements: 40, EI: 1.0, rhoA: 1.0, rhoI: 0.0}
  ends: {nose: free, tail: free}        # free | pinned | clamped
loads:                                  # reference loads
  axial_force: {nose: 0.0, tail: 1.0}   # compressive, linear between the ends
  follower: {nose: 0.0, tail: 1.0}      # tangential end forces (tail: thrust)
  speed: 0.0                            # axial speed c (velocity-induced terms)
  acceleration: 0.0                     # cdot
damping: {zeta: 0.0}                    # stiffness-proportional, at omega_1
output: {nondimensional: true}          # lambda (rhoA l^4 / EI)^(1/2), first segment
"""


def lvstab(*args: str) -> subprocess.CompletedProcess:
    """``lvstab ARGS`` in this process (:func:`workflows.cli.main`), its standard output
    and error captured and its exit code as the console entry returns it."""
    from workflows.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse's own exits (--help, the parser's errors)
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    if "--json" in args and out.getvalue().strip():  # JSON for any parser: no NaN, Infinity
        from lvstab.jsonout import loads_strict

        loads_strict(out.getvalue())
    return subprocess.CompletedProcess(["lvstab", *args], code, out.getvalue(), err.getvalue())


def lvstab_process(*args: str) -> subprocess.CompletedProcess:
    """``lvstab ARGS`` as its own process (``python -m workflows.cli``)."""
    return subprocess.run([sys.executable, "-m", "workflows.cli", *args], capture_output=True,
                          text=True, cwd=Path(__file__).parents[2], timeout=300)


@pytest.fixture
def case(tmp_path: Path) -> Path:
    path = tmp_path / "case.yaml"
    path.write_text(SECTION_9)
    return path


def test_eig_json(case):
    out = lvstab("eig", str(case), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["nondimensional"] is True
    values = [complex(*v) for v in data["eigenvalues"]]
    assert len(values) == 2 * 82
    assert [abs(v) for v in values] == sorted(abs(v) for v in values)
    elastic = sorted(abs(v.imag) for v in values[4:] if v.imag > 0)
    # Q = 1 (not Q/pi^2): the first frequency is a little below 22.373
    assert 22.0 < elastic[0] < 22.373


def test_eig_reduced_json(case):
    """``--reduced K``: the 2K eigenvalues of the first K stationary modes, the corrected
    ones and the estimate (null for the rigid-body ones), in the same units."""
    out = lvstab("eig", str(case), "--reduced", "12", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["modes"] == 12 and data["nondimensional"] is True
    assert len(data["eigenvalues"]) == len(data["corrected"]) == len(data["error_estimate"]) == 24
    assert data["error_estimate"][:4] == [None] * 4
    full = json.loads(lvstab("eig", str(case), "--json").stdout)["eigenvalues"]
    full = [complex(*v) for v in full]
    first = complex(*data["corrected"][5])  # the first elastic pair, Im > 0
    assert abs(first - full[5]) / abs(full[5]) < 1e-6
    assert 0 < data["error_estimate"][5] < 1e-6


def test_eig_reduced_rejects_k_outside_the_model(case):
    out = lvstab("eig", str(case), "--reduced", "82")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip() == ("lvstab: error: --reduced: expected a number of modes in "
                                  "1..81 (the case has 82 dofs), got 82")


def test_output_into_a_closed_pipe_ends_quietly(tmp_path):
    """``lvstab eig ... | head``: no traceback when the reader stops early."""
    path = tmp_path / "big.yaml"
    path.write_text(SECTION_9.replace("elements: 40", "elements: 400"))
    proc = subprocess.Popen([sys.executable, "-m", "workflows.cli", "eig", str(path), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=Path(__file__).parents[2])
    assert proc.stdout.read(10) == b'{\n  "eigen'
    proc.stdout.close()  # more than a pipe buffer is still to come
    assert proc.wait(timeout=300) == 1
    assert proc.stderr.read() == b""


def test_critical_is_the_table1_coalescence(case):
    out = lvstab("critical", str(case), "--vary", "load", "--range", "100:120", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["type"] == "flutter"
    # the paper's 11.11 and 23.078 to half a unit of their last digit (its Table 1 and
    # the coalescence row of docs/validation.md)
    assert data["critical"] / 9.869604401 == pytest.approx(11.11, rel=5e-4)
    assert data["frequency"] == pytest.approx(23.078, rel=1e-3)


def test_validate_json():
    out = lvstab("validate", "--json")
    assert out.returncode == 0, out.stdout + out.stderr
    cases = json.loads(out.stdout)["cases"]
    assert {"name", "reference", "computed", "rel_error", "pass"} <= set(cases[0])
    assert all(c["pass"] for c in cases) and len(cases) >= 18


@pytest.mark.parametrize(("edit", "message"), [
    (("p: 3 ", "p: 9 "), "beam.p: Input should be less than or equal to 8"),
    (("EI: 1.0", "EI: -1.0"), "beam.segments.0.EI: Input should be greater than 0"),
    (("length: 1.0", "length: 0"), "beam.segments.0.length: Input should be greater than 0"),
    (("EI: 1.0", "EI: .nan"), "beam.segments.0.EI: Input should be a finite number"),
    (("tail: free", "tail: hinged"), "beam.ends.tail: Input should be 'free', 'pinned' or"),
    (("rhoI: 0.0}", "rhoI: 0.0, stiff: 2}"), "unknown key 'stiff'; allowed: length, elements"),
    ((", rhoA: 1.0", ""), "beam.segments.0.rhoA: required field is missing"),
    (("damping: {zeta: 0.0}", "dampin: {zeta: 0.0}"), "unknown key 'dampin'; allowed: beam"),
])
def test_bad_case_files_get_one_line_and_exit_2(tmp_path, edit, message):
    path = tmp_path / "bad.yaml"
    path.write_text(SECTION_9.replace(*edit))
    out = lvstab("eig", str(path))
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], out.stderr


@pytest.mark.parametrize("bad", ["120:100", "1:1", "a:b", "5", "1:nan"])
def test_bad_range(case, bad):
    out = lvstab("critical", str(case), "--vary", "load", "--range", bad)
    assert out.returncode == 2
    expected = f"lvstab: error: --range: expected A:B with numbers A < B, got {bad!r}"
    assert out.stderr.strip() == expected


def test_missing_file():
    out = lvstab("eig", "no-such-case.yaml")
    assert out.returncode == 2 and "no-such-case.yaml: no such file" in out.stderr


@pytest.mark.parametrize(("args", "message"), [
    (("campaign", "run", "--out", "x", "--samples", "abc"),
     "lvstab: error: campaign run: argument --samples: expected an integer, got 'abc'"),
    (("critical", "c.yaml", "--vary", "mass", "--range", "1:2"),
     "lvstab: error: critical: argument --vary: invalid choice: 'mass'"),
    (("frobnicate",), "lvstab: error: argument command: invalid choice: 'frobnicate'"),
])
def test_argument_errors_are_one_line(args, message):
    out = lvstab(*args)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), out.stderr


def test_eig_count_limits_the_table(case):
    out = lvstab("eig", str(case), "--count", "6")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1 + 6 + 1 and lines[-1] == "(158 more; --count N or --json for all)"
    rows = [line.split() for line in lines[1:7]]
    assert [int(r[0]) for r in rows] == [1, 2, 3, 4, 5, 6]
    full = json.loads(lvstab("eig", str(case), "--json").stdout)["eigenvalues"]
    for r, (re, im) in zip(rows, full, strict=False):
        # printed with 10 significant digits ("%.10g"): 1e-9 relative is the last digit
        assert float(r[1]) == pytest.approx(re, rel=1e-9, abs=1e-9)
        assert float(r[2]) == pytest.approx(im, rel=1e-9, abs=1e-9)


def test_validate_markdown_is_the_documented_table():
    out = lvstab("validate", "--markdown")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "| case | reference | computed | rel. error | pass |"
    assert lines[1] == "|---|---|---|---|---|"
    page = (Path(__file__).parents[2] / "docs/validation.md").read_text()
    for line in lines[2:]:
        name = line.split("|")[1].strip()
        assert f"| {name} |" in page and line.endswith("| yes |")


@pytest.mark.parametrize(("elements", "message"), [
    ("100000", "GiB per flight state"), ("1.0e+26", "elements: Unable to parse")])
def test_a_case_too_large_for_dense_matrices_is_refused_at_once(elements, message, tmp_path):
    """Issue 16: `elements: 100000` under `critical` passed 5 GB in 12 s; now one line
    with the memory it would need, before anything is allocated."""
    import time
    case = tmp_path / "big.yaml"
    case.write_text(SECTION_9.replace("elements: 40", f"elements: {elements}"))
    start = time.perf_counter()
    r = lvstab("critical", str(case), "--vary", "load", "--range", "1:2")
    assert r.returncode == 2 and message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert time.perf_counter() - start < 30
