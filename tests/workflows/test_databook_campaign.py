"""Campaigns on a data-book vehicle (workflows.campaigns.databook): the SLS-style
frequency-domain Monte Carlo. A chunk's rows against the margins computed one by one
with the same numbers set by path, the events against their definitions, the
campaign's summary, report and refusals."""

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from fem.flight.databook.plant import load_book
from fem.flight.databook.studies import book_margins
from lvstab.errors import InputError
from tests.workflows.test_cli import lvstab
from workflows.campaigns.databook import book_events, evaluate_book_chunk

EXAMPLES = Path(__file__).parents[2] / "docs" / "examples"
CASE_D = EXAMPLES / "cr826-case-d.yaml"
FREQUENCY = "flight_points/0/modes/0/frequency"
SLOPE = "flight_points/0/modes/0/slopes/SN400"


def test_a_chunk_is_the_books_margins_sample_by_sample():
    """Each row: the book with that sample's numbers (a file path in the file's units, a
    control number) through lvstab margins' own function; a sample whose numbers make
    no book (a negative frequency) failed with the field named, the others computed."""
    vehicle = yaml.safe_load(CASE_D.read_text())
    samples = pd.DataFrame({"sample": [0, 1, 2], FREQUENCY: [38.0, -5.0, 44.0],
                            SLOPE: [0.05, 0.06, 0.07], "control/gain_scale": [1.6, 1.8, 4.0]})
    frame = evaluate_book_chunk(vehicle, None, samples)
    assert list(frame["status"]) == ["ok", "failed", "ok"]
    assert "flight_points.0.modes.0.frequency" in frame["message"][1]
    for i in (0, 2):
        row = samples.iloc[i]
        book = load_book(CASE_D, {FREQUENCY: row[FREQUENCY], SLOPE: row[SLOPE],
                                  "control/gain_scale": row["control/gain_scale"]})
        r = book_margins(book)
        assert frame["rigid_phase_margin_deg"][i] == pytest.approx(
            r.shaped("rigid_phase_margin_deg")[0].min(), abs=1e-12)
        assert frame["closed_loop_stable"][i] == bool(r.closed_loop_stable[0].all())
    # K_A = 4 is past case D's crossing at 3.7: unstable, and its onset is the book's point
    assert not frame["closed_loop_stable"][2] and frame["onset_axis"][2] == 152.0
    events = book_events(frame[frame["status"] == "ok"], {"rigid_gain_db": 6,
                         "rigid_phase_deg": 30, "bending_gain_db": 6, "bending_phase_deg": 30})
    assert list(events["closed_loop_unstable"]) == [False, True]
    assert events["any"].all()  # case D's rigid phase margin is 19 degrees


def test_a_data_book_campaign_end_to_end(tmp_path, client):
    """lvstab campaign run on a data book: the summary's event counts are the stored
    rows' own, and the report writes its page."""
    from lvstab.schema import validate
    from workflows.campaigns.config import CampaignConfig
    from workflows.campaigns.lifecycle import create, execute, summary

    config = validate(CampaignConfig, {
        "vehicle": str(CASE_D),
        "parameters": {FREQUENCY: {"dist": "normal", "mean": 41.1, "std": 4.1},
                       "control/gain_scale": {"dist": "uniform", "low": 1.4, "high": 4.2}},
        "design": {"method": "lhs", "samples": 24, "seed": 3}})
    campaign = create(config, tmp_path / "c")
    execute(campaign, client, progress=False)
    s = summary(tmp_path / "c").as_dict()
    assert s["kind"] == "databook" and s["n"] == 24 and s["complete"]
    results = campaign.results()
    unstable = int((~results["closed_loop_stable"]).sum())
    assert s["control"]["events"]["closed_loop_unstable"]["failures"] == unstable
    assert unstable == int((results["control/gain_scale"] > 3.705).sum())  # its crossing
    assert s["closed_loop_onset"]["runs"] == unstable
    text = lvstab("campaign", "summary", str(tmp_path / "c"))
    assert "a data-book vehicle" in text.stdout and f"{unstable} of 24" in text.stdout
    data = json.loads(lvstab("campaign", "summary", str(tmp_path / "c"), "--json").stdout)
    assert data["control"]["events"]["any"]["n"] == 24
    from workflows.reports.campaign_report import build

    page = build(tmp_path / "c", client).read_text()
    stored = json.loads((tmp_path / "c" / "report" / "summary.json").read_text())
    assert stored["campaign"]["control"] == data["control"]
    from workflows.reports.page import fmt

    p_any = data["control"]["events"]["any"]["p"]
    assert "runs of the data book" in page
    assert fmt("campaign.control.events.any.p", p_any) in page


@pytest.mark.parametrize("parameters, message", [
    ({"stiffness_scale": {"dist": "normal", "mean": 1, "std": 0.1}}, "named parameters"),
    ({"flight_points/0/modes/0/mass": {"dist": "normal", "mean": 1, "std": 0.1}},
     "no such number"),
    ({"control/nonsense": {"dist": "normal", "mean": 1, "std": 0.1}}, "no such control number"),
])
def test_refusals_before_anything_is_written(tmp_path, parameters, message):
    from lvstab.schema import validate
    from workflows.campaigns.config import CampaignConfig
    from workflows.campaigns.lifecycle import create

    config = validate(CampaignConfig, {"vehicle": str(CASE_D), "parameters": parameters})
    with pytest.raises(InputError, match=message):
        create(config, tmp_path / "c")
    assert not (tmp_path / "c").exists()


def test_a_chunk_records_the_slosh_margins():
    """A book with slosh: each pendulum's margin over its requirement in its own column
    (the margins' slosh margin over 30 degrees, phase stabilised here), and its event."""
    vehicle = yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())
    path = "flight_points/0/slosh/0/length"
    frame = evaluate_book_chunk(vehicle, None, pd.DataFrame({"sample": [0, 1],
                                                             path: [2.73, 2.2]}))
    for i, length in enumerate((2.73, 2.2)):
        book = load_book(EXAMPLES / "cr826-slosh.yaml", {path: length})
        r = book_margins(book)
        assert list(r.shaped("slosh_kind")[0][0]) == ["phase", "phase"]
        for k in range(2):
            assert frame[f"slosh_{k + 1}_margin_ratio"][i] == pytest.approx(
                r.shaped("slosh_margin")[0][0, k] / 30.0, rel=1e-12)
    events = book_events(frame, {"rigid_gain_db": 6, "rigid_phase_deg": 30,
                                 "bending_gain_db": 6, "bending_phase_deg": 30})
    assert set(events) >= {"slosh_1", "slosh_2"}
