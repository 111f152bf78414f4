"""The independent check figure: check points the solver never saw, and frames it names."""

import numpy as np
import pytest

from waterway_gui.core.georef.blocks import make_ground
from waterway_gui.core.georef.check import split_ties
from waterway_gui.core.refine.epoch import check_refinement, refine_epoch
from waterway_gui.core.survey.pose import Pose
from waterway_gui.core.survey.reader import read_survey


def _turned(pose: Pose, deg: float) -> Pose:
    """The pose turned about the vertical (computed here, not with the core's helper)."""
    a = np.radians(deg)
    rz = np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1]])
    return Pose(pose.C, rz @ pose.R)


@pytest.fixture(scope="module")
def refined(sim_small):
    s = read_survey(sim_small / "before")
    g = make_ground(s)
    return refine_epoch(s, g), g


def test_check_points_are_held_out_of_the_fit(refined):
    res, _ = refined
    fit, held = split_ties(res.ties)
    for t, f, h in zip(res.ties, fit, held):
        assert f.count + h.count == t.count
        if t.count >= 8:
            assert h.count >= 2
            # no check point is among the points the solver was given
            fit_rows = {tuple(r) for r in np.round(f.uv_i, 1)}
            assert not any(tuple(r) in fit_rows for r in np.round(h.uv_i, 1))
    assert sum(h.count for h in held) >= 0.15 * sum(t.count for t in res.ties)


def test_check_figure_of_a_good_block_is_sub_pixel_and_names_nobody(refined):
    res, _ = refined
    c = res.check.summary()
    assert c["count"] > 100 and c["pairs"] >= 15
    assert c["p95_px"] < 1.5 and c["median_px"] < 0.6
    assert c["flagged"] == [] and c["unverified"] == []
    assert res.raw.p95_px > 8.0


@pytest.mark.parametrize("k,deg", [(5, 90.0), (0, 180.0)])
def test_check_figure_names_a_frame_turned_after_refinement(refined, k, deg):
    res, g = refined
    _, held = split_ties(res.ties)
    poses = list(res.refinement.poses)
    poses[k] = _turned(poses[k], deg)
    c = check_refinement(res.survey, poses, g, res.gsd, res.ties, held)
    assert c.flagged == [res.survey.names[k]]
    assert c.p95_px > 20 * res.check.p95_px
    bad = [p for p in c.pairs if p.bad]
    assert bad and all(k in (p.i, p.j) for p in bad)


def test_check_pass_reuses_the_tie_pass_features_and_finds_the_same(refined, monkeypatch):
    """Given the tie pass's frame features, the check's fresh matching pass runs no SIFT for a
    frame seen there and gives the check figure it gives computing them afresh (a frame's
    features do not depend on the poses); even with a frame turned, which changes the pairs."""
    from waterway_gui.core.georef import blocks, matching

    res, g = refined
    _, held = split_ties(res.ties)
    poses = list(res.refinement.poses)
    poses[5] = _turned(poses[5], 90.0)
    fresh = check_refinement(res.survey, poses, g, res.gsd, res.ties, held)

    features: dict = {}
    blocks.survey_ties(res.survey, res.survey.poses(), g, features=features)
    assert len(features) == len(res.survey.exposures)
    calls = []
    real = matching.detect_features
    monkeypatch.setattr(matching, "detect_features", lambda *a, **k: calls.append(1) or real(*a, **k))
    reused = check_refinement(res.survey, poses, g, res.gsd, res.ties, held, features=features)
    assert calls == []
    assert reused.summary() == fresh.summary() and reused.flagged == [res.survey.names[5]]
