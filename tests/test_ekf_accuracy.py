"""EKF-RTS as accurate as the bundle adjustment (issue #16), judged on what neither solver fitted:
held-out check points and the block shape against the simulator's truth."""

import json

import numpy as np
import pytest

from waterway_gui.core.georef.blocks import make_ground, survey_ties
from waterway_gui.core.georef.check import check_block, split_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.survey.reader import read_survey

RATIO = 1.15   # EKF-RTS may be this much worse than the bundle adjustment


def _shape_rms(points: np.ndarray, truth: np.ndarray) -> float:
    """RMS distance (m) left after the least-squares 2D similarity taking ``points`` onto
    ``truth`` (computed here, independently of the core's fit)."""
    a, b = points - points.mean(0), truth - truth.mean(0)
    u, sv, vt = np.linalg.svd(a.T @ b)
    d = np.sign(np.linalg.det(u @ vt))
    rot = (u @ np.diag([1.0, d]) @ vt).T
    scale = (sv * [1.0, d]).sum() / (a ** 2).sum()
    return float(np.sqrt(((scale * a @ rot.T - b) ** 2).sum(1).mean()))


@pytest.fixture(scope="module")
def solved(sim_small):
    """EKF-RTS and bundle adjustment on the same fitted ties; check figure and shape of each."""
    s = read_survey(sim_small / "before")
    g = make_ground(s)
    poses = s.poses()
    ties = survey_ties(s, poses, g)
    gsd = default_gsd(poses, s.camera, g)
    fit, held = split_ties(ties)
    truth = {t["recorded"]["image"]: t["true"] for t in
             json.loads((sim_small / "truth" / "before_poses.json").read_text())}
    true_en = np.array([[truth[x.name]["e"], truth[x.name]["n"]] for x in s.exposures])
    out = {}
    for method in ("ekf-rts", "ba"):
        ref = refine_survey(s, fit, g, gsd, method)
        check = check_block(held, ref.poses, s.camera, g, gsd, s.names)
        out[method] = (check, _shape_rms(np.array([p.C[:2] for p in ref.poses]), true_en))
    return out


def test_check_points_as_good_as_bundle_adjustment(solved):
    ekf, ba = solved["ekf-rts"][0], solved["ba"][0]
    assert ekf.count == ba.count > 100
    assert ekf.median_px <= RATIO * ba.median_px
    assert ekf.p95_px <= RATIO * ba.p95_px


def test_block_shape_as_good_as_bundle_adjustment(solved):
    """Camera centres against the truth after the best similarity (what no datum choice moves):
    the filter's sweeps used to settle on a fixed point of their own, 2x the adjustment's."""
    ekf, ba = solved["ekf-rts"][1], solved["ba"][1]
    assert ekf <= RATIO * ba


def test_terrain_refinement_keeps_its_seams_on_the_dem(tmp_path):
    """Over banks and dikes with the DEM, the refined block stays where the ties across relief
    put it: moving it onto the GNSS positions afterwards (as on a plane) shifted every frame
    against the DEM and opened the check seams from p95 0.7 to 2-3.7 px. The after epoch is not
    worse than the before."""
    from tests.conftest import small_config
    from waterway_gui.core.sim.simulate import simulate

    simulate(tmp_path, small_config(terrain=True))
    figures = {}
    for epoch in ("before", "after"):
        s = read_survey(tmp_path / epoch)
        g = make_ground(s, dem=tmp_path / "truth" / "dem.tif")
        ties = survey_ties(s, s.poses(), g)
        gsd = default_gsd(s.poses(), s.camera, g)
        fit, held = split_ties(ties)
        ref = refine_survey(s, fit, g, gsd, "ekf-rts")
        assert "terrain" in ref.info["datum"]["note"]
        figures[epoch] = check_block(held, ref.poses, s.camera, g, gsd, s.names).p95_px
    assert figures["before"] < 1.0 and figures["after"] < 1.0, figures
