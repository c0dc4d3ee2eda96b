"""Every ``--json`` output is JSON that any parser reads: no ``NaN`` or ``Infinity``
(undefined numbers are ``null``), no traceback after the work is done.

Every test's ``lvstab(... "--json")`` is parsed by a parser that refuses non-finite
constants (:func:`tests.workflows.test_cli.lvstab`); here the commands no other test
drives with ``--json`` run on small cases, every reliability method among them, and
:func:`test_every_command_with_json_is_driven_by_a_test` keeps the list complete as
commands are added."""

import argparse
import re
from pathlib import Path

import pytest

from lvstab.jsonout import loads_strict
from tests.workflows.test_cli import lvstab
from tests.workflows.test_rare_events import TWO as RARE_EVENTS_CASE

pytestmark = pytest.mark.xdist_group("json-outputs")

ROOT = Path(__file__).parents[2]

# The rare-event tests' two-input case, a quarter of its samples, m_req 0.95
TWO = RARE_EVENTS_CASE.replace("samples: 64", "samples: 16").replace("m_req: 0.85", "m_req: 0.95")
# A sweep that ends below every onset (the nominal one is Mach 1.05): every run censored.
CENSORED = TWO.replace("m_req: 0.95", "m_req: 0.8\nmach: {min: 0.3, max: 0.9}")


def commands_with_json() -> list[tuple[str, ...]]:
    """Every command (its words) whose parser has ``--json``."""
    from workflows.cli import build_parser

    def walk(p: argparse.ArgumentParser, path: tuple[str, ...] = ()):
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    yield from walk(sub, (*path, name))
        if path and any("--json" in a.option_strings for a in p._actions):
            yield path
    return list(walk(build_parser()))


def test_every_command_with_json_is_driven_by_a_test():
    """Each command with ``--json`` is called with it somewhere in the tests, so that
    the strict parse of :func:`lvstab` reads its output."""
    texts = {p: p.read_text() for p in (ROOT / "tests").rglob("test_*.py")}
    missing = []
    for words in commands_with_json():
        call = re.compile(r"lvstab\(\s*" + r",\s*".join(f'"{w}"' for w in words)
                          + r'[^()]*?(?:\([^()]*\)[^()]*?)*"--json"', re.S)
        if not any(call.search(text) for text in texts.values()):
            missing.append(" ".join(words))
    assert not missing, f"no test runs these with --json: {missing}"


def test_the_cli_writes_what_it_can_and_names_the_rest(capsys):
    """A result with a value that has no JSON form: the document is still printed (the
    value null) and one line on stderr names its place."""
    from workflows.cli.options import print_json

    print_json({"p": 0.5, "extra": {"handle": object()}})
    out = capsys.readouterr()
    assert loads_strict(out.out) == {"p": 0.5, "extra": {"handle": None}}
    assert out.err.strip() == "lvstab: written as null (no JSON form): extra.handle (object)"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("json")
    (root / "two.yaml").write_text(TWO)
    (root / "censored.yaml").write_text(CENSORED)
    return {"root": root, "two": root / "two.yaml", "censored": root / "censored.yaml"}


@pytest.fixture(scope="module")
def remote(cluster, tmp_path_factory) -> list[str]:
    """``--scheduler`` and ``--security`` of the module's cluster: the commands run on it
    (a local cluster's own start, seconds each, is tested in test_lifecycle)."""
    from tests.workflows.test_lifecycle import security_file

    return ["--scheduler", cluster.scheduler_address,
            "--security", str(security_file(cluster, tmp_path_factory.mktemp("tls")))]


@pytest.fixture(scope="module")
def censored(files, remote) -> Path:
    """A finished campaign whose every run is censored (its sweep ends at Mach 0.9)."""
    out = files["root"] / "censored"
    r = lvstab("campaign", "run", str(files["censored"]), "--out", str(out), *remote,
               "--no-progress", "--json")
    assert r.returncode == 0, r.stderr
    return out


def test_a_campaign_whose_every_run_is_censored(censored, remote):
    """``campaign run``, ``resume`` and ``summary`` with ``--json``: the onset mean and its
    interval do not exist and are null; the text says why, with the share."""
    summary = lvstab("campaign", "summary", str(censored), "--json")
    resumed = lvstab("campaign", "resume", str(censored), *remote, "--no-progress", "--json")
    for r in (summary, resumed):
        assert r.returncode == 0, r.stderr
        s = loads_strict(r.stdout)
        assert s["n"] == 16 and s["shares"]["censored"] == 1.0 and s["p_failure"] == 0.0
        assert s["onset_mean"] is None and s["onset_mean_ci"] == [None, None]
        assert s["onset_std"] is None
    text = lvstab("campaign", "summary", str(censored)).stdout
    assert "nan" not in text.lower()
    assert ("onset Mach         none: no run became unstable before the sweep's end "
            "(16 of 16 censored, share 1.000)") in text


# form, sorm, is and auto each run a FORM search on the FE model (a quarter to half a
# minute each): their JSON in make test-slow, the default suite's the two sampling ones
# (the surrogate-assisted route's FORM JSON is in the default suite, test_cli_surrogate)
SLOW = pytest.mark.slow


@pytest.mark.parametrize("method, budget", [
    ("subset", 60), ("mc", 24), pytest.param("form", 50, marks=SLOW),
    pytest.param("sorm", 100, marks=SLOW), pytest.param("is", 40, marks=SLOW),
    pytest.param("auto", 300, marks=SLOW)])
def test_every_reliability_method_prints_strict_json(files, remote, method, budget):
    """Each ``--method`` with ``--json`` on a two-input FE case (eight reduced modes, a
    small budget): a document the strict parser reads, with the documented keys."""
    r = lvstab("reliability", str(files["two"]), "--method", method, "--budget", str(budget),
               *remote, "--json")
    assert r.returncode == 0, r.stderr
    data = loads_strict(r.stdout)
    documented = ("method", "p_failure", "ci", "cov", "beta", "design_point", "importance",
                  "n_fe", "n_surrogate", "m_req", "details")  # docs/architecture.md
    assert set(documented) <= set(data), set(documented) - set(data)
    assert data["method"] == method and data["n_fe"] > 0
    if method != "auto":  # auto keeps "about" its budget (docs/reliability.md): its
        assert data["n_fe"] <= budget  # check's least level is 200 samples (issue 40)
    assert 0.0 <= data["p_failure"] <= 1.0


def test_margins_json_carries_the_delay_margin():
    """``lvstab margins --json``: strict, with the delay margin per flight state and its
    minimum (the smallest delay that brings a crossover to -180 deg), as docs/control.md
    lists it."""
    r = lvstab("margins", "--vehicle", "default-controlled", "--points", "6", "--json")
    assert r.returncode == 0, r.stderr
    data = loads_strict(r.stdout)
    delay = data["delay_margin_s"]
    assert len(delay) == len(data["mach"]) == 6
    finite = [d for d in delay if d is not None]
    assert finite and all(d > 0 for d in finite)
    assert data["minimum"]["delay_margin_s"]["value"] == pytest.approx(min(finite))
    assert "delay_margin_s" in lvstab("margins", "--vehicle", "default-controlled",
                                      "--points", "6").stdout


def modal_test(tmp_path: Path) -> Path:
    test = tmp_path / "test.yaml"
    assert lvstab("modal-test", "--set", "stiffness_scale=0.95", "--out", str(test)
                  ).returncode == 0
    return test


def test_calibrate_refuses_a_run_too_short_to_sample(files, tmp_path):
    """``--max-steps`` below the burn-in and one block (at 200 the sampler never sampled
    and emcee raised after the burn-in): refused before any work, nothing written."""
    short = lvstab("calibrate", str(files["two"]), "--test", str(modal_test(tmp_path)),
                   "--out", str(tmp_path / "short"), "--max-steps", "200")
    assert short.returncode == 2 and "--max-steps" in short.stderr
    assert not (tmp_path / "short").exists()


@pytest.mark.slow  # a quarter of a minute of eigen-solutions
def test_calibrate_json(files, tmp_path):
    """``lvstab calibrate --json`` on a short run (the sampler may stop early: a result
    with its diagnostics, strict, and exit code 1 saying so)."""
    test = modal_test(tmp_path)
    r = lvstab("calibrate", str(files["two"]), "--test", str(test), "--out",
               str(tmp_path / "cal"), "--ess", "10", "--max-steps", "400", "--json")
    assert r.returncode in (0, 1), r.stderr  # 1: stopped at --max-steps, said so
    data = loads_strict(r.stdout)
    assert {"inputs", "posterior", "ess", "converged"} <= set(data)
    assert r.returncode == (0 if data["converged"] else 1)


def test_every_key_the_docs_name_in_json_is_there(files, censored):
    """The keys docs/control.md lists for ``margins --json`` and docs/architecture.md's
    JSON table for ``campaign summary`` are in the outputs."""
    control = (ROOT / "docs/control.md").read_text()
    listed = control[control.index("JSON keys: "):].split(". ", 1)[0]
    keys = re.findall(r"`([a-z_0-9]+)`", listed)
    assert "delay_margin_s" in keys
    data = loads_strict(lvstab("margins", "--vehicle", "default-controlled", "--points", "4",
                               "--json").stdout)
    assert set(keys) <= set(data), set(keys) - set(data)
    page = (ROOT / "docs/architecture.md").read_text()
    row = next(line for line in page.splitlines() if line.startswith("| `campaign summary`"))
    keys = re.findall(r"`([a-z_0-9]+)`", row.split("|")[2])
    summary = loads_strict(lvstab("campaign", "summary", str(censored), "--json").stdout)
    assert set(keys) <= set(summary), set(keys) - set(summary)
