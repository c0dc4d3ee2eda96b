"""The reliability report of a small campaign: figures, numbers, and a real render."""

import html.parser
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("report")


def value_at(summary: dict, key: str):
    """The test's own walk of a dotted key (list indices as numbers)."""
    node = summary
    for part in key.split("."):
        node = node[int(part)] if part.isdigit() and isinstance(node, list) else node[part]
    return node


def shown(key: str, value) -> str:
    """How docs/report.md says a number is shown, restated here: probabilities with four
    decimals (the rare-event ones as x.xxxe-yy), Sobol indices, importance factors,
    coefficients of variation, shares and coverage with three, R^2 with four, errors
    in Mach as x.xxe-yy, counts as integers, other numbers with four decimals (four
    significant digits from 1e5 up)."""
    last = key.rsplit(".", 1)[-1]
    if value is None or isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if key.startswith("rare_events.methods.") and (last == "p_failure" or ".ci." in key):
        return f"{value:.3e}"
    if key.startswith(("campaign.p_failure", "reliability.p_")) or last == "p_failure":
        return f"{value:.4f}"
    if (key.startswith(("sobol.", "rare_events.importance.")) or "shares" in key
            or last in ("coverage95", "cov")):
        return f"{value:.3f}"
    if last == "r2":
        return f"{value:.4f}"
    if last in ("rmse", "mae", "max_error", "rmse_quadratic", "rmse_gp"):
        return f"{value:.2e}"
    return f"{value:.4g}" if abs(value) >= 1e5 else f"{value:.4f}"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from workflows.campaigns.cluster import dask_client
    from workflows.campaigns.config import default_campaign, with_overrides
    from workflows.campaigns.lifecycle import create, execute
    from workflows.reports.campaign_report import build

    out = tmp_path_factory.mktemp("r") / "c"
    with dask_client(workers=2) as client:
        execute(create(with_overrides(default_campaign(), samples=64), out), client,
                progress=False)
        page = build(out, client, n_surrogate=100_000, max_verify=16, sweep_points=40)
    return page, json.loads((page.parent / "summary.json").read_text())


class Page(html.parser.HTMLParser):
    """Collects the images, the number spans, and the text outside them."""

    def __init__(self):
        super().__init__()
        self.images, self.numbers, self.text, self._span, self._skip = [], [], [], None, 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        if tag == "span" and attrs.get("class") == "num":
            self._span = [attrs["data-key"], attrs["data-value"], ""]
        if tag in ("code", "style", "title"):
            self._skip += 1

    def handle_endtag(self, tag):
        if tag == "span" and self._span is not None:
            self.numbers.append(tuple(self._span))
            self._span = None
        if tag in ("code", "style", "title"):
            self._skip -= 1

    def handle_data(self, data):
        if self._span is not None:
            self._span[2] += data
        elif not self._skip:
            self.text.append(data)


def parse(page: Path) -> Page:
    p = Page()
    p.feed(page.read_text())
    return p


def test_every_figure_is_a_png(report):
    page, _ = report
    images = parse(page).images
    # distribution, convergence, parameters, importance, Sobol, parity, locus, mode
    assert len(images) == 8
    assert sorted(images) == sorted(p.name for p in page.parent.glob("*.png"))
    for name in images:
        data = (page.parent / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name


def test_every_number_on_the_page_is_the_summary_number(report):
    page, summary = report
    p = parse(page)
    assert len(p.numbers) > 60
    for key, value, text in p.numbers:
        assert json.loads(value) == value_at(summary, key), key
        assert text == shown(key, value_at(summary, key)), key
    # the headline and the table must show the campaign's own estimate
    keys = {k for k, _, _ in p.numbers}
    assert {"campaign.p_failure", "campaign.p_failure_ci.0", "reliability.p_failure",
            "surrogate.rmse", "nominal.onset_mach", "sobol.stiffness_scale.ST"} <= keys
    # no decimal number anywhere else (versions and the creation time excepted)
    rest = " ".join(p.text)
    rest = re.sub(r"python .*?distributed \S+", "", rest, flags=re.S)
    rest = re.sub(r"created \S+", "", rest)
    assert re.findall(r"\d+\.\d+", rest) == []


def test_model_form_section_and_conclusions_name_the_form(report):
    """Issue 10: the page says which model form the probabilities rest on and shows the
    nominal vehicle under every preset."""
    page, s = report
    assert s["model"]["name"] == "paper"
    assert [r["model"] for r in s["model_forms"]] == ["paper", "consistent-loads", "body-frame"]
    text = page.read_text()
    assert "<h2>Model form</h2>" in text
    keys = {k for k, _, _ in parse(page).numbers}
    assert {f"model_forms.{i}.onset.mach" for i in range(3)} <= keys
    conclusion = "".join(part.get("text", "") for part in s["conclusions"])
    assert "computed under the model form 'paper'" in conclusion


def test_rare_events_section(report):
    """Issue 11: beta, the design point, the importance factors and every method's
    estimate with its interval and FE cost; the methods agree with each other and
    with the Monte Carlo estimates (the default limit state is nearly linear)."""
    from scipy import stats

    page, s = report
    r = s["rare_events"]
    assert r["converged"] and [m["method"] for m in r["methods"]] == ["form", "sorm", "is"]
    assert "<h2>Rare events</h2>" in page.read_text()
    form, sorm, is_ = r["methods"]
    assert form["p_failure"] == pytest.approx(stats.norm.sf(r["beta"]))
    assert sum(r["importance"].values()) == pytest.approx(1.0)
    assert set(r["design_point"]) == set(s["inputs"]["parameters"])
    assert 0 < form["n_fe"] <= 50 and sorm["n_fe"] == form["n_fe"] + 2 * len(r["importance"])
    assert is_["n_surrogate"] > 0 and is_["cov"] <= 0.1
    # SORM's correction is small for small curvatures: within 10 %
    assert sorm["p_failure"] == pytest.approx(form["p_failure"], rel=0.1)
    # importance sampling (surrogate-assisted, FE near the limit state) inside the plain
    # Monte Carlo interval of the campaign's own FE runs
    low, high = s["campaign"]["p_failure_ci"]
    assert low <= is_["p_failure"] <= high
    keys = {k for k, _, _ in parse(page).numbers}
    assert {"rare_events.beta", "rare_events.methods.2.ci.0",
            "rare_events.importance.stiffness_scale"} <= keys


def test_summary_numbers_are_consistent(report):
    """The summary against the campaign's own results, computed here."""
    import pandas as pd

    page, s = report
    parts = sorted((page.parents[1] / "results").glob("part-*.parquet"))
    results = pd.concat(pd.read_parquet(p) for p in parts)
    ok = results[results["status"] == "ok"]
    k = int(((ok["onset_mach"] < s["campaign"]["m_req"]) & ~ok["censored"]).sum())
    assert s["campaign"]["p_failure"] == k / len(ok) and s["campaign"]["n_below"] == k
    assert 0 <= s["reliability"]["p_failure"] <= 1
    assert s["campaign"]["n"] == 64
    low, high = s["campaign"]["p_failure_ci"]
    assert low <= s["campaign"]["p_failure"] <= high
    assert s["reliability"]["plain_monte_carlo"]["p_failure"] == s["campaign"]["p_failure"]
    # nearly additive onset: total indices sum to about 1; 0.15 covers the Saltelli
    # estimators' error at the report's sample size (their 95 % half-widths, ~0.02 each)
    assert sum(v["ST"] for v in s["sobol"].values()) == pytest.approx(1, abs=0.15)
    assert s["nominal"]["onset_mach"] == pytest.approx(1.0525, abs=5e-4)  # 4 digits


def test_page_renders_in_headless_chromium(report, tmp_path):
    from PIL import Image

    page, _ = report
    browser = shutil.which("chromium")
    assert browser, "chromium is missing: `make browser` installs it (Debian's package)"
    shot = tmp_path / "shot.png"
    out = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                          "--disable-quic", "--no-first-run", "--disable-background-networking",
                          "--disable-component-update", "--disable-sync",
                          f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1200,3000",
                          f"--screenshot={shot}", page.resolve().as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert shot.is_file(), out.stderr[-1000:]
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.shape[0] >= 2000
    # text, tables and figures cover some, not all, of the page: a blank page has no ink,
    # an error page or a black render nearly all (the rendered report measures ~0.1)
    ink = (pixels < 200).mean()
    assert 0.02 < ink < 0.6 and pixels.std() > 20


HOSTILE = "<script>document.body.appendChild(document.createElement('pwned'))</script>"
HOSTILE_KEY = '"><img src=x onerror=alert(1)>'  # no dots: it travels inside a number's key


def test_hostile_names_and_manifest_fields_are_shown_not_run(report, tmp_path):
    """Issue 16: a vehicle name, an edited manifest field, a model name and a parameter
    name that carry markup are escaped, in text and in the attributes of the number
    spans; Chromium's DOM after loading holds none of the elements they would add."""
    from workflows.reports.campaign_report import render

    _, s = report
    hostile = json.loads(json.dumps(s))
    hostile["inputs"]["vehicle"] = HOSTILE
    hostile["inputs"]["created"] = HOSTILE  # manifest fields are covered by no hash
    hostile["inputs"]["versions"]["python"] = HOSTILE
    hostile["model"]["name"] = HOSTILE
    hostile["inputs"]["parameters"] = {HOSTILE_KEY: {"dist": "normal", "mean": 1.0,
                                                     "std": 0.1}}
    html = render(hostile)
    assert "<script>" not in html and "<img src=x" not in html
    target = tmp_path / "index.html"
    target.write_text(html)
    browser = shutil.which("chromium")
    assert browser, "chromium is missing: `make browser` installs it (Debian's package)"
    out = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                          "--no-first-run", "--disable-background-networking",
                          f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom",
                          target.resolve().as_uri()], capture_output=True, text=True,
                         timeout=120)
    dom = out.stdout
    assert "</html>" in dom, out.stderr[-1000:]
    assert "<pwned" not in dom and "<script" not in dom
    assert re.search(r"<img[^>]*onerror", dom) is None
    assert "&lt;script&gt;" in dom  # shown as text
    # the parameter's numbers are still found by their (escaped) keys
    keys = {k for k, _, _ in parse(target).numbers}
    assert f"inputs.parameters.{HOSTILE_KEY}.mean" in keys


def test_the_baselines_are_shown_under_their_own_names(report):
    """The quadratic surface's and the Gaussian process's test RMSE, as the trained
    model's metadata records them (another file than the summary), each in the page
    right after its own label."""
    page, s = report
    meta = json.loads((page.parent.parent / "surrogate" / "metadata.json").read_text())
    assert meta["metrics"]["rmse_quadratic"] != meta["metrics"]["rmse_gp"]
    text = " ".join(page.read_text().split())
    for label, key in (("quadratic response surface RMSE", "rmse_quadratic"),
                       ("Gaussian process RMSE", "rmse_gp")):
        value = meta["metrics"][key]
        assert s["surrogate"][key] == value
        span = re.search(re.escape(label) + r' <span class="num" data-key="([^"]+)" '
                         r'data-value="([^"]+)"', text)
        assert span is not None, label
        assert span.group(1) == f"surrogate.{key}" and float(span.group(2)) == value
