"""POS refinement on a simulated 10 % overlap survey: seams, pose errors, NIS consistency."""

import json
from dataclasses import replace

import numpy as np
import pytest

from waterway_gui.core.georef.blocks import make_ground, survey_seams, survey_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.refine.run import refine_survey, write_refined_pos, write_residual_table
from waterway_gui.core.survey.ground import GroundPlane
from waterway_gui.core.survey.reader import read_survey


def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, float]:
    """Rotation (deg) and scale of the least-squares 2D similarity from ``src`` onto ``dst``
    (computed here, independently of the core's fit)."""
    a, b = src - src.mean(0), dst - dst.mean(0)
    u, sv, vt = np.linalg.svd(a.T @ b)
    rot = (u @ vt).T
    return float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0]))), float(sv.sum() / (a ** 2).sum())


@pytest.fixture(scope="module")
def setup(sim_small):
    s = read_survey(sim_small / "before")
    g = make_ground(s)
    poses = s.poses()
    ties = survey_ties(s, poses, g)
    gsd = default_gsd(poses, s.camera, g)
    raw = survey_seams(s, poses, g, ties, gsd)
    truth = json.loads((sim_small / "truth" / "before_poses.json").read_text())
    return s, g, ties, gsd, raw, truth


@pytest.mark.parametrize("method,p95_max", [("ekf-rts", 1.5), ("ekf", 1.5), ("ba", 1.0)])
def test_refinement_makes_seams_sub_pixel(setup, method, p95_max):
    s, g, ties, gsd, raw, truth = setup
    ref = refine_survey(s, ties, g, gsd, method)
    new = survey_seams(s, ref.poses, ref.ground, ties, gsd)     # on the plane it solved on
    assert raw.p95_px > 8.0
    assert new.p95_px < p95_max and new.p95_px < 0.15 * raw.p95_px
    true_yaw = np.array([t["true"]["yaw"] for t in truth])
    raw_yaw = np.array([x.yaw for x in s.exposures])
    new_yaw = raw_yaw + ref.corrections[:, 3]
    assert np.median(np.abs(new_yaw - true_yaw)) < np.median(np.abs(raw_yaw - true_yaw))


def test_nis_mostly_inside_bound(setup):
    s, g, ties, gsd, _, _ = setup
    ref = refine_survey(s, ties, g, gsd, "ekf")
    nis = np.array([r.nis for r in ref.residuals])
    bound = np.array([r.nis_bound for r in ref.residuals])
    ok = np.isfinite(nis)
    assert ok.sum() >= len(nis) - 1
    assert np.mean(nis[ok] <= bound[ok]) >= 0.8


def test_refined_pos_csv_reads_back(setup, tmp_path):

    s, g, ties, gsd, _, _ = setup
    ref = refine_survey(s, ties, g, gsd, "ekf-rts")
    write_refined_pos(tmp_path / "r.csv", s, ref)
    write_residual_table(tmp_path / "e.csv", s, ref)
    back = read_survey(s.folder, pos_csv=tmp_path / "r.csv")
    got = back.grid_positions()
    want = s.grid_positions() + ref.corrections[:, :3]
    assert np.max(np.abs(got - want)) < 1e-3
    assert len((tmp_path / "e.csv").read_text().splitlines()) == len(s.exposures) + 1


def test_refined_pos_keeps_the_ground_of_the_refinement(setup, tmp_path):
    """The ground elevation of a survey read with a POS table comes from altitude minus relative
    altitude; with the refined altitudes that moved the ground by the median height correction,
    and the DOM no longer had the geometry the refinement found. The refined CSV states its ground
    under each exposure: read back, it is the plane the refinement solved on, slope and all."""
    s, g, ties, gsd, _, _ = setup
    ref = refine_survey(s, ties, g, gsd, "ekf-rts", datum="gnss")
    assert abs(np.median(ref.corrections[:, 2])) > 0.05      # heights were corrected
    write_refined_pos(tmp_path / "r.csv", s, ref)
    back = read_survey(s.folder, pos_csv=tmp_path / "r.csv")
    assert back.ground_z == pytest.approx(s.ground_z, abs=1e-3)
    g2 = make_ground(back)
    assert g2.slope == pytest.approx(ref.ground.slope, abs=1e-6)
    seam_back = survey_seams(back, back.poses(), g2, ties, gsd).p95_px
    seam_ref = survey_seams(s, ref.poses, ref.ground, ties, gsd).p95_px
    assert seam_back == pytest.approx(seam_ref, abs=0.05)
    # a refinement on a sloping plane: the CSV's ground under each exposure reads back as it
    c = s.grid_positions()[:, :2].mean(axis=0)
    tilted = replace(ref, ground=GroundPlane(s.ground_z, (0.012, -0.004), (float(c[0]), float(c[1]))))
    write_refined_pos(tmp_path / "t.csv", s, tilted)
    g3 = make_ground(read_survey(s.folder, pos_csv=tmp_path / "t.csv"))
    assert g3.tilted and g3.slope == pytest.approx(tilted.ground.slope, abs=1e-6)
    at = back.grid_positions()
    np.testing.assert_allclose(g3.elevation(at[:, 0], at[:, 1]), tilted.ground.elevation(at[:, 0], at[:, 1]), atol=2e-4)


def test_gnss_datum_keeps_the_seams_and_improves_positions(setup):
    """restore_datum moves every ground point by one similarity: seams unchanged, the block now
    has the GNSS positions' rotation and scale, and frame positions stay as near the truth. (With
    independent POS priors the filter's block wandered and the GNSS datum brought the positions
    nearer; with the flight-wide bias model the solver's own block already has the GNSS rotation
    to 0.001 deg, and either was within 10 % of the other. With the error model estimated from
    the ties (#37) the solver's block is nearer the truth than the GNSS datum puts it: 0.154 m
    against 0.201 m after the common offset, both well below the raw POS.)"""
    s, g, ties, gsd, _, truth = setup
    true_en = {t["recorded"]["image"]: (t["true"]["e"], t["true"]["n"]) for t in truth}
    true = np.array([true_en[x.name] for x in s.exposures])
    plain = refine_survey(s, ties, g, gsd, "ekf-rts", datum="solver")
    fixed = refine_survey(s, ties, g, gsd, "ekf-rts", datum="gnss")
    p_seam = survey_seams(s, plain.poses, g, ties, gsd).p95_px
    f_seam = survey_seams(s, fixed.poses, g, ties, gsd).p95_px
    assert abs(f_seam - p_seam) < 0.05
    raw = np.array([p.C[:2] for p in s.poses()])
    en = np.array([p.C[:2] for p in fixed.poses])
    angle, scale = _similarity(en, raw)
    assert abs(angle) < 1e-6
    assert abs(scale - 1) < 1e-9

    def offset_removed(poses):
        d = np.array([p.C[:2] for p in poses]) - true
        return float(np.sqrt(((d - d.mean(0)) ** 2).sum(1).mean()))

    assert offset_removed(fixed.poses) <= 1.5 * offset_removed(plain.poses)
    assert offset_removed(fixed.poses) < 0.6 * offset_removed(s.poses())


def test_refine_command_datum_choice(setup, tmp_path, capsys):
    """`refine --datum solver` keeps the solver's block; the default gives it the GNSS datum; both
    write the ground they were refined on."""
    from waterway_gui.cli import main

    s = setup[0]
    out = {}
    for datum in ("gnss", "solver"):
        path = tmp_path / f"{datum}.csv"
        assert main(["refine", str(s.folder), "--out", str(path), "--datum", datum]) == 0
        out[datum] = read_survey(s.folder, pos_csv=path)
        assert out[datum].ground_z == pytest.approx(s.ground_z, abs=1e-3)
    raw = s.grid_positions()[:, :2]

    def rotation_to_raw(sv):
        return abs(_similarity(sv.grid_positions()[:, :2], raw)[0])

    assert rotation_to_raw(out["gnss"]) < 1e-4
    assert rotation_to_raw(out["solver"]) > 10 * rotation_to_raw(out["gnss"])
    with pytest.raises(SystemExit):
        main(["refine", str(s.folder), "--out", str(tmp_path / "x.csv"), "--datum", "ties"])
    assert "invalid choice" in capsys.readouterr().err
