"""Time-domain margins (fem.flight.transient.time_margins) of the controlled vehicle:
each at least its frozen-time minimum along the same trajectory (a slowly varying
loop diverges only where its frozen states are unstable long enough), each
divergence a frozen instability where it grows, and the search's refusal."""

import pytest
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.variants import with_values
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.studies.time_domain import time_domain_check
from fem.flight.transient.schedule import schedule
from lvstab.errors import InputError

pytestmark = pytest.mark.xdist_group("control")


@pytest.fixture(scope="module")
def check():
    return time_domain_check(load_vehicle("default-controlled"))  # the page's settings


def test_each_time_domain_margin_is_at_least_its_frozen_minimum(check):
    """Upper gain, lower gain and delay margins: the time domain's at least the frozen
    minimum of the same six-mode model (to the search's bracket)."""
    t, f = check["time"], check["frozen"]
    assert t["gain_high"]["db"] >= f["rigid_gain_margin_high_db"]["value"] - 0.2
    assert t["gain_low"]["db"] <= f["rigid_gain_margin_low_db"]["value"] + 0.2
    assert t["delay"]["value"] >= f["delay_margin_s"]["value"] - 0.002
    assert not any(t[k]["at_least"] for k in ("gain_high", "gain_low", "delay"))


def test_the_upper_gain_margins_divergence_is_a_frozen_instability_where_it_grows(check):
    """At the gain where the response first diverges, the frozen closed loop is unstable
    at the window's end (where it has grown) and stable at lift-off: the divergence is
    the loop's own, not the integration's."""
    vehicle = load_vehicle("default-controlled")
    found = check["time"]["gain_high"]
    hot = with_values(vehicle, {"control/gain_scale": found["value"]})
    s = schedule(hot, Parameters(), 0.0, 4.1, node_step=0.5)
    assert torch.linalg.eigvals(s.A[-1, 0]).real.max() > 0
    # stable but for the translation's drift (6e-5 /s: 0.03 % over the burn)
    assert torch.linalg.eigvals(s.A[0, 0]).real.max() < 1e-3
    assert found["start"] is not None and 0 < found["mach"] < 2.9
    assert found["bracket"][0] < found["value"] == found["bracket"][1]


def test_a_law_that_already_diverges_has_no_margin_to_scale():
    from fem.flight.transient.time_margins import time_margins

    unstable = with_values(load_vehicle("default-controlled"), {"control/gain_scale": 0.2})
    with pytest.raises(InputError, match="already diverges"):
        time_margins(unstable, points=4, rounds=1)


def test_the_simulate_page_quotes_these_margins(check):
    """docs/simulate.md's table is this computation's (the search's default grids)."""
    from pathlib import Path

    page = (Path(__file__).parents[2] / "docs" / "simulate.md").read_text()
    t, f = check["time"], check["frozen"]
    for row in (f"| upper gain | {t['gain_high']['db']:.2f} dB | Mach {t['gain_high']['mach']:.2f} "
                f"| {f['rigid_gain_margin_high_db']['value']:.2f} dB |",
                f"| lower gain | {t['gain_low']['db']:.2f} dB | Mach {t['gain_low']['mach']:.2f} "
                f"| {f['rigid_gain_margin_low_db']['value']:.2f} dB |",
                f"| delay | {t['delay']['value']:.3f} s | Mach {t['delay']['mach']:.2f} "
                f"| {f['delay_margin_s']['value']:.3f} s |"):
        assert row in page, row
