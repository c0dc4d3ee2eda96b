"""Docs that run: every YAML block of the case-format page loads and solves, the
validation page is the table the code computes, and the README starts with the
two commands."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from fem.case import Case
from fem.critical import critical_parameter

ROOT = Path(__file__).parents[1]


def yaml_blocks(page: str) -> list[str]:
    return re.findall(r"```yaml\n(.*?)```", (ROOT / page).read_text(), flags=re.S)


@pytest.mark.parametrize("block", yaml_blocks("docs/case-format.md"))
def test_case_format_examples_solve(block):
    case = Case.from_dict(yaml.safe_load(block))
    values = case.eigenvalues()
    assert values.size == 2 * case.mesh.ndof and np.all(np.isfinite(values))


def test_case_format_claims_hold():
    first, beck, moving, _ = (Case.from_dict(yaml.safe_load(b))
                              for b in yaml_blocks("docs/case-format.md"))
    claims = [(first, "load", 100, 120, 109.69), (beck, "load", 15, 25, 20.051),
              (moving, "speed", 1, 5, np.pi)]
    for case, vary, lo, hi, stated in claims:
        crit, _ = critical_parameter(case.evaluator(vary), lo, hi, n_rigid=case.mesh.n_rigid)
        assert crit.value == pytest.approx(stated, abs=5e-3)  # the page's digits (109.69 ...)


FREQUENCY_ROUNDOFF = 1e-9
"""Relative round-off of a computed frequency across CPUs and processes (LAPACK's
paths differ): about eps ||A|| / |lambda|, below 1e-9 for the unit-beam cases (the
EI x 1000 row, a few 1e-6, is the vehicle's and has its own tolerance below)."""


def printed(value: float) -> float:
    """Half a unit of the last digit of ``value`` printed with 10 significant digits."""
    return 0.5 * 10.0 ** (np.floor(np.log10(abs(value))) - 9) if value else 0.0


def h_refined_spread() -> float:
    """How far the p-versus-h bound (the h-refined error extrapolated to the p mesh's
    dofs on the least-squares line through ``log e`` against ``log dofs``) can move with
    the frequencies' round-off: ``e_i = omega_i / exact - 1`` moves by
    ``FREQUENCY_ROUNDOFF (1 + e_i)``, its log by that over ``e_i`` (4e-5 at the finest
    mesh's 2.6e-5), and the extrapolated log by the fit's weights times those."""
    from fem.validation import H_REFINED, P_REFINED, convergence_errors

    hd, he = convergence_errors(*H_REFINED)
    pd, _ = convergence_errors(*P_REFINED)
    design = np.column_stack([np.log(hd), np.ones(hd.size)])
    weights = np.array([np.log(pd[-1]), 1.0]) @ np.linalg.pinv(design)
    value = float(np.exp(weights @ np.log(he)))
    return value * float(np.abs(weights) @ (FREQUENCY_ROUNDOFF * (1 + he) / he))


def test_validation_page_is_the_computed_table():
    """The page's table is what ``run_all`` computes, to the digits it prints: a fixed
    reference to half a unit of its 10th digit; a computed reference (the p-versus-h
    bound) to the spread the frequencies' round-off gives it; computed values to
    their eigenvalue round-off."""
    from fem.flight.studies.checks import run_all

    rows = {}
    for line in (ROOT / "docs/validation.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 5 and cells[0] not in ("case", "---"):
            rows[cells[0]] = cells
    results = run_all()
    assert set(rows) == {r.name for r in results}
    spread = {"p-refined error below h-refined at equal dofs": h_refined_spread()}
    for r in results:
        _, reference, computed, error, passed = rows[r.name]
        allowed = printed(r.reference) + spread.get(r.name, 0.0)
        assert float(reference) == pytest.approx(r.reference, rel=0, abs=allowed), r.name
        assert passed == ("yes" if r.passed else "NO")
        assert (error == "bound") == (r.kind == "bound")
        if r.kind == "bound":  # the rigid block's round-off scatter: below the bound, any
            assert float(computed) < float(reference)  # digits (MKL's varies by process)
        else:  # eigenvalue round-off differs between CPUs and processes (MKL code paths):
            # about eps ||A|| / |lambda|, a few 1e-6 for the EI x 1000 row (its ||A|| is
            # 1000 times the vehicle's), below 1e-9 for the others
            assert float(computed) == pytest.approx(r.computed, rel=1e-5)


def test_readme_starts_with_the_two_commands():
    head = (ROOT / "README.md").read_text().splitlines()[:12]
    text = "\n".join(head)
    assert "make demo" in text and "make test" in text


def test_the_readme_is_read_in_five_minutes():
    """At most 150 lines: what lvstab is, the two commands, the demo, what you can do,
    where the docs are; the rest lives in docs/."""
    assert len((ROOT / "README.md").read_text().splitlines()) <= 150


BUILD_WORDS = re.compile(r"\b(this|previous|last|later|next|latest|earlier) stop\b|\bstop's\b"
                         r"|\bsession\b|the issue's (own )?run|\bissues? ?[#-]?[0-9]+"
                         r"|\bround (one|two|three|four)\b", re.I)


def pages_for_users() -> list[Path]:
    """The README, every page of docs/ and the report's templates."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
            *sorted((ROOT / "workflows/reports/templates").glob("*.j2"))]


def test_the_docs_describe_the_product_not_how_it_was_built():
    """No words of how the work was organised (a stop, a session, an issue's number or
    run) in the README, docs/ or the report; the history of figures is CHANGELOG.md's,
    in release terms."""
    found = [f"{p.relative_to(ROOT)}:{n}: {line.strip()[:80]}"
             for p in pages_for_users() for n, line in enumerate(p.read_text().splitlines(), 1)
             if BUILD_WORDS.search(line)]
    assert not found, "\n".join(found)
    assert BUILD_WORDS.search("as measured at this stop") and BUILD_WORDS.search("issue 39's")
    assert not BUILD_WORDS.search("the search stops at the origin")  # the verb is fine


def test_the_readme_links_only_pages_that_exist():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#]+)", text) + re.findall(r"\b(docs/[\w.-]+\.md)", text)
    assert links and all((ROOT / link).is_file() for link in links), links


def test_cli_page_example_prints_what_it_says(tmp_path):
    import subprocess
    import sys

    text = (ROOT / "docs/cli.md").read_text()
    case = re.search(r"<<'YAML'\n(.*?)YAML\n", text, flags=re.S).group(1)
    stated = re.search(r"# (critical load: .*)\n", text).group(1)
    (tmp_path / "table1.yaml").write_text(case)
    out = subprocess.run([sys.executable, "-m", "workflows.cli", "critical", "table1.yaml",
                          "--vary", "load", "--range", "100:120"], cwd=tmp_path,
                         capture_output=True, text=True, env={"PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == stated


def test_campaign_page_example_is_a_valid_campaign():
    """The vehicle-inputs example: its paths exist on the default vehicle, its field
    expands (the campaign it would run, bound before anything is written)."""
    from fem.flight.definition.spec import default_vehicle_spec
    from workflows.campaigns.config import CampaignConfig

    text = (ROOT / "docs/campaign-format.md").read_text()
    block = re.search(r"<<'CAMPAIGN'\n(.*?)CAMPAIGN\n", text, flags=re.S).group(1)
    config = CampaignConfig.model_validate(yaml.safe_load(block))
    bound = config.bound(default_vehicle_spec().model_dump(mode="json"))
    assert bound.paths == ["segments/stage 1/E_over_rho", "segments/payload bay/mass_per_length"]
    assert bound.field.terms == 18  # the element integrals (docs/model.md)


def test_calibration_page_example_is_what_it_says():
    """The modal-test example: its campaign validates, the sed line makes a valid posterior
    campaign of it, and the true article's stage 1 is 8 % softer than the file's."""
    from fem.flight.definition.spec import default_vehicle_spec
    from workflows.campaigns.config import CampaignConfig, stiffness_inputs

    text = (ROOT / "docs/calibration.md").read_text()
    blocks = re.findall(r"<<'CAMPAIGN'\n(.*?)CAMPAIGN\n", text, flags=re.S)
    block = next(b for b in blocks if "stage 2/E_over_rho" in b)
    config = CampaignConfig.model_validate(yaml.safe_load(block))
    assert stiffness_inputs(config) == ["stiffness_scale", "segments/stage 1/E_over_rho",
                                        "segments/stage 2/E_over_rho"]
    old, new = re.search(r"sed 's\|(.*?)\|(.*?)\|'", text).groups()
    assert block.count(old) == 1
    posterior = CampaignConfig.model_validate(yaml.safe_load(block.replace(old, new)))
    assert posterior.design.method == "posterior" and posterior.design.samples == 512
    value = float(re.search(r'modal-test --set "segments/stage 1/E_over_rho=(\d+)"', text)[1])
    stage = next(s for s in default_vehicle_spec().segments if s.name == "stage 1")
    assert value == pytest.approx(0.92 * stage.E_over_rho, rel=1e-12)


@pytest.mark.parametrize("block", yaml_blocks("docs/vehicle-format.md"))
def test_vehicle_format_examples_are_the_built_in_vehicles(block, tmp_path):
    """The complete example is the default vehicle; the control block is the
    default-controlled vehicle's (with three filters added: the page shows the keys);
    the point masses sit at the default vehicle's nodes; the stick table, written from
    the default vehicle, reads back as its segments; the tank is default-liquid's; the
    data book is docs/examples/cr826-case-d.yaml (its slopes at two of its three
    stations)."""
    from fem.flight.definition.spec import default_controlled_spec
    from fem.flight.definition.vehicle import VehicleSpec, default_vehicle

    data = yaml.safe_load(block)
    if "slosh" in data:  # a flight point's slosh keys: those of docs/examples/cr826-slosh.yaml
        point = yaml.safe_load((ROOT / "docs/examples/cr826-slosh.yaml").read_text())[
            "flight_points"][0]
        assert all(point[k] == data[k] for k in ("mass", "axial_acceleration"))
        assert {**point["slosh"][0], "damping": 0.0} == data["slosh"][0]
        return
    if data.get("kind") == "databook":
        from fem.flight.databook.spec import databook_spec, load_databook

        shown = databook_spec(data)
        book = load_databook(ROOT / "docs/examples/cr826-case-d.yaml")
        assert shown.control == book.control and shown.conventions == book.conventions
        for a, b in zip(shown.flight_points, book.flight_points, strict=True):
            assert a.model_dump(exclude={"modes"}) == b.model_dump(exclude={"modes"})
            for ma, mb in zip(a.modes, b.modes, strict=True):
                assert ma.model_dump(exclude={"slopes"}) == mb.model_dump(exclude={"slopes"})
                assert ma.slopes.items() <= mb.slopes.items()
        return
    if "segments" in data:
        spec = VehicleSpec.model_validate(data)
        default = default_vehicle().spec
        assert spec.segments == default.segments and spec.motor == default.motor
        return
    if "masses" in data:  # point masses on the default vehicle, at its nodes
        spec = VehicleSpec.model_validate({**default_vehicle().spec.model_dump(), **data})
        assert [m.station for m in spec.masses] == [3.2, 40.0]
        return
    if "tanks" in data:  # the built-in default-liquid's tank
        from fem.flight.definition.spec import default_liquid_spec

        assert [t.model_dump() for t in VehicleSpec.model_validate(
            {**default_liquid_spec().model_dump(), **data}).tanks] == [
            t.model_dump() for t in default_liquid_spec().tanks]
        return
    if "stick" in data:  # the default vehicle's segments as a stick table read back
        from fem.flight.definition.spec import load_vehicle_spec
        from tests.fem.test_vehicle_masses import write_stick

        default = default_vehicle().spec
        assert write_stick(tmp_path, default, data["stick"]) == data["stick"]["length"]
        spec = load_vehicle_spec(tmp_path / "v.yaml")
        assert [s.name for s in spec.segments] == [s.name for s in default.segments]
        return
    built_in = default_controlled_spec()
    spec = VehicleSpec.model_validate({**built_in.model_dump(), **data})
    assert len(spec.control.filters) == 3
    assert spec.control.model_copy(update={"filters": []}) == built_in.control


@pytest.mark.slow  # the analyses behind every figure, recomputed: forty seconds
def test_figures_script_runs_and_the_pages_quote_its_numbers(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("figures", ROOT / "docs/figures.py")
    figures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figures)
    numbers = figures.main(tmp_path, points=30)
    for name in ("mach-sweep.png", "thrust-sweep.png", "pc-profile.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sweep_page = (ROOT / "docs/analysis-mach-sweep.md").read_text()
    assert f"**Mach {numbers['onset']['mach']:.3f}**" in sweep_page
    assert f"Mach {numbers['onset_pc_profile']['mach']:.3f}" in sweep_page
    assert f"the onset is Mach {numbers['onset_narrow_profile']['mach']:.3f}" in sweep_page
    growth = numbers["rigid_growth_mach_0_05"]
    assert (f"{growth['all terms on']:.3f} 1/s with every term on, "
            f"{growth['aerodynamics off (K_AR, C_AR)']:.3f} with the aerodynamic terms off, "
            f"{growth['C_1 off']:.3f} with `C_1` off, {growth['K_a1 off']:.3f} with `K_a1` off "
            f"and {growth['C_1 and K_a1 off']:.3f} with both off") in " ".join(sweep_page.split())
    forms = {r["model"]: r for r in numbers["model_forms"]}
    assert f"onset moves to Mach {forms['consistent-loads']['onset']['mach']:.4f}" in " ".join(
        sweep_page.split())
    thrust_page = (ROOT / "docs/analysis-thrust-sweep.md").read_text()
    critical = numbers["thrust_critical"]
    assert f"`Q/pi^2 = {critical['without']:.2f}`" in thrust_page
    assert f"`Q/pi^2 = {critical['with']:.3f}`" in thrust_page
    assert f"`Q/pi^2 = {critical['without_undamped']:.2f}`" in thrust_page
    terms_page = (ROOT / "docs/analysis-terms.md").read_text()
    for key in ("terms_mach_2_5", "terms_mach_3_0"):
        for row in numbers[key]:
            assert f"| `{row['term']}` | {tuple(row['entry'])} | {row['value']:.6g} |" \
                in terms_page
    validation_page = (ROOT / "docs/validation.md").read_text()
    for row in numbers["paper"]:  # the side-by-side table, formatted here independently
        ours = "—" if row["product"] is None else f"{row['product']:.6g}"
        diff = "—" if row["rel_diff"] is None else f"{row['rel_diff']:.2e}"
        assert (f"| {row['item']} | {row['paper']:g} | {ours} | {diff} | {row['verdict']} | "
                f"{row['note']} |") in validation_page, row["item"]


@pytest.mark.parametrize("block", yaml_blocks("docs/campaign-format.md"))
def test_campaign_format_examples_validate(block):
    from fem.flight.definition.spec import default_vehicle_spec
    from workflows.campaigns.config import CampaignConfig

    config = CampaignConfig.model_validate(yaml.safe_load(block))
    if config.vehicle.startswith("docs/examples/"):  # a data book: bound to its own file
        vehicle = yaml.safe_load((ROOT / config.vehicle).read_text())
    else:
        vehicle = default_vehicle_spec().model_dump(mode="json")
    assert config.bound(vehicle).names


def table_rows(text: str, columns: int) -> dict[str, list[str]]:
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == columns and not set(cells[0]) <= {"-"}:
            rows[cells[0]] = cells
    return rows


def test_model_page_model_form_table_quotes_the_computed_numbers():
    import json

    numbers = json.loads((ROOT / "docs/figures/numbers.json").read_text())
    rows = table_rows((ROOT / "docs/model.md").read_text(), 3)
    for r in numbers["model_forms"]:
        cells = next(v for k, v in rows.items() if k.startswith(f"`{r['model']}`"))
        o, pitch = r["onset"], r["rigid_pitch_at_rest"]
        if o["censored"]:
            assert cells[1].startswith(f"none up to burnout (Mach {o['mach']:g})")
        else:
            assert cells[1] == f"Mach {o['mach']:.4f}, {o['type']} of bending mode {o['branch']}"
        if pitch[1] > 0:
            assert cells[2] == f"{pitch[0]:.3f} ± {pitch[1]:.3f}i 1/s"
        else:
            assert cells[2].startswith(f"{pitch[0]:.3f}")


def test_architecture_page_lists_every_module_and_the_status_keys(tmp_path):
    """The layer table names exactly the modules each package has, and the documented
    keys of ``campaign status --json`` are the ones it prints."""
    page = (ROOT / "docs/architecture.md").read_text()
    rows = table_rows(page, 3)
    rooms = ("workflows.campaigns", "workflows.studies", "workflows.reports",
             "workflows.interfaces")
    flight = tuple(f"fem.flight.{room}" for room in ("definition", "ascent", "loop", "search",
                                                     "studies", "databook"))
    for layer in ("lvstab", "fem", "fem.flight", *flight, "uq", "surrogates", "workflows",
                  *rooms):
        folder = ROOT.joinpath(*layer.split("."))
        have = {p.stem for p in folder.glob("*.py") if p.stem != "__init__"}
        have |= {p.name + "/" for p in folder.iterdir()  # subpackages, the page templates
                 if ((p / "__init__.py").is_file() or p.name == "templates")
                 and p.name not in ("flight", "data") and layer != "workflows"}
        listed = set(re.findall(r"`([a-z_][a-z_0-9]*/?)`", rows[f"`{layer}`"][1]))
        assert listed == have, layer
    # every room of workflows has its row, and its __init__ says what it holds
    assert {f"workflows.{p.name}" for p in (ROOT / "workflows").iterdir()
            if (p / "__init__.py").is_file()} == {*rooms, "workflows.cli"}
    assert all(f"`{room}`" in rows for room in (*rooms, "workflows.cli"))
    from workflows.campaigns.config import default_campaign
    from workflows.campaigns.lifecycle import create
    from workflows.campaigns.manifest import status
    create(default_campaign().model_copy(update={"design": default_campaign().design.model_copy(
        update={"samples": 4})}), tmp_path / "c")
    keys = set(status(tmp_path / "c").as_dict()) - {"failed"}
    documented = set(re.findall(r"`([a-z_]+)`", table_rows(page, 2)["`campaign status`"][1]))
    assert keys <= documented


@pytest.mark.parametrize("block", yaml_blocks("docs/modal-test-format.md"))
def test_modal_test_format_examples_load_and_build(block):
    from lvstab.schema import validate
    from workflows.campaigns.modal_test import ModalTest, build_article

    test = validate(ModalTest, yaml.safe_load(block))
    article = build_article(test, ROOT)
    assert article.frequencies(np.zeros((1, article.n_elem)), test.highest).shape == (1, 2)


def test_the_flight_control_section_quotes_its_script():
    """docs/validation.md's CR-826 table and the data-book comparison are what
    docs/flight_control.py computes now (its rows, the figures aside)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("flight_control",
                                                  ROOT / "docs/flight_control.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    page = (ROOT / "docs/validation.md").read_text()
    lines = set(page.splitlines())
    missing = ["| " + " | ".join(row) + " |" for row in [*script.rows(), *script.export_rows()]
               if "| " + " | ".join(row) + " |" not in lines]
    assert not missing, missing
