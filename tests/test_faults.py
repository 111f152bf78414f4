"""Gross POS faults injected by the simulator are detected, repaired and reported; the refined
seams come back to those of the same survey without the fault."""

import warnings

import pytest

from waterway_gui.core.errors import WaterwayWarning
from waterway_gui.core.georef.blocks import image_loader, make_ground, survey_seams, survey_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.refine.robust import check_and_repair
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.sim.simulate import Faults, SimConfig, simulate
from waterway_gui.core.survey.reader import read_survey


def _cfg(faults=None):
    # The faults are injected in the before flight; the after flight is not simulated.
    return SimConfig(n_strips=3, frames_per_strip=5, scale=0.15, seed=3, faults=faults or Faults(),
                     after_epoch=False)


def _refined_p95(folder):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        s = read_survey(folder)
    g = make_ground(s)
    s, repairs, excluded = check_and_repair(s, image_loader(s), g)
    poses = s.poses()
    ties = survey_ties(s, poses, g)
    gsd = default_gsd(poses, s.camera, g)
    ref = refine_survey(s, ties, g, gsd, "ekf-rts")
    return survey_seams(s, ref.poses, ref.ground, ties, gsd).p95_px, repairs, s


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    out = tmp_path_factory.mktemp("nofault")
    simulate(out, _cfg())
    p95, repairs, _ = _refined_p95(out / "before")
    return p95, repairs


def test_no_fault_reports_no_repair(baseline):
    p95, repairs = baseline
    assert [r for r in repairs if r.kind != "note"] == []
    assert p95 < 1.5


@pytest.mark.parametrize("faults,expect", [
    (Faults(reversed_yaw_strip=1), "yaw inconsistent"),
    (Faults(altitude_drift_m=20.0), "altitude drift"),
    (Faults(gps_jump=(7, 30.0)), "position jump"),
    (Faults(zero_gimbal=True), "gimbal angles recorded as all zeros"),
    (Faults(missing_gps=2), "no GPS"),
], ids=["reversed-yaw-strip", "altitude-drift-20m", "gps-jump-30m", "zero-gimbal", "missing-gps"])
def test_fault_detected_repaired_and_seams_recover(tmp_path, baseline, faults, expect):
    simulate(tmp_path, _cfg(faults))
    p95, repairs, s = _refined_p95(tmp_path / "before")
    hits = [r for r in repairs if expect in r.problem]
    assert hits, f"fault not reported; repairs: {repairs}"
    if faults.reversed_yaw_strip is not None:
        assert {x.strip for x in s.exposures if any(r.image == x.name for r in hits)} == {1}
    if faults.gps_jump is not None:
        assert len(hits) == 1
    if faults.altitude_drift_m:
        # Repaired, not only suspected: a suspect names the last frame and changes nothing.
        assert {r.kind for r in hits} == {"repair"} and len(hits) >= len(s.exposures) // 2, hits
    print(f"{expect}: refined seam p95 {p95:.2f} px (no fault {baseline[0]:.2f} px)")
    assert p95 <= 1.5 * baseline[0] + 0.1


def test_half_water_reach_without_faults_reports_no_repair(tmp_path):
    """Frames over water give a few false whole-frame matches (repeated texture, glint): one with a
    degenerate scale used to flip ten frames by 90° and fit an absurd altitude drift."""
    from waterway_gui.core.sim.simulate import SimConfig, simulate

    simulate(tmp_path, SimConfig(n_strips=3, frames_per_strip=8, scale=0.15, seed=11, river_fraction=0.5,
                                 after_epoch=False))
    s = read_survey(tmp_path / "before")
    _, repairs, excluded = check_and_repair(s, image_loader(s), make_ground(s))
    # A weak hint may be reported as suspect; the POS is never changed without a fault.
    assert [r for r in repairs if r.kind == "repair"] == [] and excluded == []
    assert len([r for r in repairs if r.kind == "suspect"]) <= 1
