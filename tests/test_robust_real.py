"""The robust POS stage on surveys rendered from real aerial imagery (Mavic Mini woodland and
grass, DSIFN villages): no repair where no fault was injected, the injected fault repaired on
exactly its frame, and the DOM not scrambled (it matches the true orthophoto block by block)."""

import json
import warnings

import pytest

from waterway_gui.core.errors import WaterwayWarning
from waterway_gui.core.georef.blocks import image_loader, make_ground
from waterway_gui.core.georef.check import check_block, split_ties
from waterway_gui.core.ortho.mosaic import survey_mosaic
from waterway_gui.core.refine.epoch import refine_epoch
from waterway_gui.core.refine.robust import check_and_repair
from waterway_gui.core.sim.evaluate import dom_geometry_error, survey_with_true_pos
from waterway_gui.core.sim.simulate import Faults, PosErrorModel, SimConfig, simulate
from waterway_gui.core.survey.ground import GroundPlane
from waterway_gui.core.survey.reader import read_survey


def _survey(tmp_path, real_data, texture, seed, faults=None):
    simulate(tmp_path, SimConfig(n_strips=3, frames_per_strip=5, scale=0.1, seed=seed, texture=texture,
                                 texture_dir=str(real_data), faults=faults or Faults()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        s = read_survey(tmp_path / "before")
    return s, make_ground(s)


def test_woodland_survey_without_fault_gets_no_repair(tmp_path, real_data):
    """Mini woodland texture, seed 3: the old stage turned 6 fault-free frames by -90 deg here.
    The check points are right (the true poses agree with them), so what they flag is real."""
    s, g = _survey(tmp_path, real_data, "mini", 3)
    res = refine_epoch(s, g)
    assert [r for r in res.repairs if r.kind == "repair"] == []
    survey_mosaic(res.survey, res.refinement.poses, g, tmp_path / "dom.tif")
    err = dom_geometry_error(tmp_path / "dom.tif", tmp_path / "truth" / "before_ortho.tif")
    assert err["matched_fraction"] > 0.97 and err["local"]["p95"] < 1.0, err
    true = survey_with_true_pos(res.survey, tmp_path / "truth" / "before_poses.json")
    ground = GroundPlane(json.loads((tmp_path / "truth" / "scene.json").read_text())["ground_z"])
    _, held = split_ties(res.ties)
    at_truth = check_block(held, true.poses(), true.camera, ground, res.gsd, true.names)
    assert at_truth.count > 100 and at_truth.p95_px < 1.0 and at_truth.flagged == []


@pytest.mark.parametrize("texture,seed,frame,deg", [("mini", 1, 9, 180.0), ("dsifn", 4, 6, 90.0)])
def test_single_frame_turn_is_repaired_on_that_frame_only(tmp_path, real_data, texture, seed, frame, deg):
    s, g = _survey(tmp_path, real_data, texture, seed, Faults(yaw_turn_frames={frame: deg}))
    truth = json.loads((tmp_path / "truth" / "before_poses.json").read_text())
    name = truth[frame]["recorded"]["image"]
    res = refine_epoch(s, g)
    turned = [r.image for r in res.repairs if r.kind == "repair" and "yaw" in r.problem]
    assert turned == [name]
    survey_mosaic(res.survey, res.refinement.poses, g, tmp_path / "dom.tif")
    err = dom_geometry_error(tmp_path / "dom.tif", tmp_path / "truth" / "before_ortho.tif")
    assert err["matched_fraction"] > 0.97, err


def test_narrow_field_overlap_ties_its_frame_by_area_matching(tmp_path, real_data):
    """DSIFN seed 1: frame 10 overlaps land only along a 13 m band of fields shared with frame 11
    (frames 8 and 9 are river), where SIFT keeps 4 matches; that frame kept its raw POS error and
    the DOM's internal error was p95 4.8 px. Area matching ties every frame, its ties agree with
    the true poses, and the DOM is within 1 px of the true orthophoto."""
    s, g = _survey(tmp_path, real_data, "dsifn", 1)
    res = refine_epoch(s, g)
    true = survey_with_true_pos(res.survey, tmp_path / "truth" / "before_poses.json")
    ground = GroundPlane(json.loads((tmp_path / "truth" / "scene.json").read_text())["ground_z"])
    tied = {k for t in res.ties if t.count >= 8 for k in (t.i, t.j)}
    assert tied == set(range(len(s.exposures)))
    at_truth = check_block(res.ties, true.poses(), true.camera, ground, res.gsd, true.names)
    assert at_truth.p95_px < 1.0 and at_truth.flagged == [], at_truth.p95_px
    survey_mosaic(res.survey, res.refinement.poses, g, tmp_path / "dom.tif")
    err = dom_geometry_error(tmp_path / "dom.tif", tmp_path / "truth" / "before_ortho.tif")
    assert err["shape"]["p95"] < 1.0 and err["local"]["p95"] < 1.0, err


@pytest.mark.parametrize("texture,seed", [("mini", 2), ("dsifn", 3)])
def test_reversed_strip_under_consumer_yaw_scatter_is_repaired_whole(tmp_path, real_data, texture, seed):
    """A reversed strip among yaws that scatter 5° per exposure with frames 10-15° off (a real
    consumer flight's class): every frame of it is turned, and no other. Within the strip both
    frames of a pair are off alike, so only their overlap's side tells (the old stage tested one
    frame turned at a time and missed 3 of the 6 frames here, 1 with dsifn seed 3), and a frame
    14° further off than its hypothesis puts its overlap outside the match gate unless the
    residual yaw is searched too."""
    simulate(tmp_path, SimConfig(n_strips=3, frames_per_strip=6, scale=0.15, seed=seed, texture=texture,
                                 texture_dir=str(real_data), errors=PosErrorModel.consumer(),
                                 faults=Faults(reversed_yaw_strip=1), after_epoch=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        s = read_survey(tmp_path / "before")
    truth = json.loads((tmp_path / "truth" / "before_poses.json").read_text())
    want = {t["recorded"]["image"] for t in truth if t["true"]["strip"] == 1}
    _, repairs, _ = check_and_repair(s, image_loader(s), make_ground(s))
    turned = {r.image: r.problem for r in repairs if r.kind == "repair" and "yaw" in r.problem}
    assert set(turned) == want
    assert all("-180°" in p or "+180°" in p for p in turned.values()), turned
