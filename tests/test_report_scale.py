"""The scale label tells a reduced scale (fewer runs, ticks) from another setup (another
track): a 200-run laps_original on ``cross`` is not "reduced scale"."""

from __future__ import annotations

import pytest

from hebbrun.core.published import DEFAULT_SUITES_DIR, References, load_suites
from hebbrun.core.scale import check_scale

PUBLISHED = ("200 runs per arm, protocol.ticks = 10,000, protocol.learning = true, "
             "env.track = raahn")


@pytest.fixture(scope="module")
def spec():
    return References(load_suites(DEFAULT_SUITES_DIR)).spec_for("laps_original", "laps")


def check(spec, ticks=10000, track="raahn", runs=200):
    arms = {arm: {"env.track": track} for arm in ("hebbian", "raahn")}
    return check_scale(spec, {"protocol.ticks": ticks, "protocol.learning": True}, arms,
                       {arm: runs for arm in arms})


def test_another_track_at_full_scale_is_another_setup(spec):
    scale = check(spec, track="cross")
    assert not scale.comparable and scale.kind == "another setup"
    assert scale.text() == ("Another setup, not comparable: env.track = cross (published: "
                            f"{PUBLISHED}). Published values and differences are not shown.")


def test_fewer_runs_and_ticks_are_a_reduced_scale(spec):
    scale = check(spec, ticks=300, runs=4)
    assert scale.kind == "reduced scale"
    assert scale.text().startswith("Reduced scale, not comparable: protocol.ticks = 300; "
                                   "4 runs per arm (published: ")


def test_both_are_named(spec):
    scale = check(spec, ticks=300, track="cross")
    assert scale.kind == "reduced scale and another setup"
    assert scale.text().startswith("Reduced scale and another setup, not comparable: "
                                   "protocol.ticks = 300; env.track = cross")


def test_more_ticks_than_published_is_another_setup(spec):
    assert check(spec, ticks=20000).kind == "another setup"


def test_the_published_scale_is_comparable(spec):
    scale = check(spec)
    assert scale.comparable and scale.kind == ""
    assert scale.text().startswith("At the published scale (")
