"""Simulator: what it writes reads back exactly, and the geometry round-trips sub-pixel."""

import json

import numpy as np
import pytest

from waterway_gui.cli import main
from waterway_gui.core.survey.ground import GroundPlane, ground_points
from waterway_gui.core.survey.pose import Pose
from waterway_gui.core.survey.reader import read_survey


def test_info_reads_back_recorded_pos(sim_small, capsys):
    assert main(["info", str(sim_small / "before"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    truth = json.loads((sim_small / "truth" / "before_poses.json").read_text())
    by_name = {r["image"]: r for r in info["images"]}
    assert len(by_name) == len(truth) == 12
    for t in truth:
        rec, got = t["recorded"], by_name[t["recorded"]["image"]]
        assert abs(got["lat"] - rec["lat"]) < 1e-6 and abs(got["lon"] - rec["lon"]) < 1e-6
        assert got["yaw"] == pytest.approx(rec["yaw"], abs=1e-3)
    assert sorted({r["strip"] for r in info["images"]}) == [0, 1, 2]
    assert [r["strip"] for r in info["images"]] == [t["true"]["strip"] for t in truth]


def test_true_pose_projects_ground_back_sub_pixel(sim_exact):
    s = read_survey(sim_exact / "before")
    truth = json.loads((sim_exact / "truth" / "before_poses.json").read_text())
    ground = GroundPlane(s.ground_z)
    for pose, t in zip(s.poses(), truth):
        assert np.allclose(pose.C, [t["true"]["e"], t["true"]["n"], t["true"]["z"]], atol=2e-3)
        u = np.array([3.0, 260.0, 520.0])
        v = np.array([5.0, 200.0, 390.0])
        pts = ground_points(pose, s.camera, ground, u, v)
        u2, v2, _ = pose.project(s.camera, pts)
        assert np.max(np.hypot(u2 - u, v2 - v)) < 1e-3


def test_simulated_frame_matches_truth_ortho(sim_exact):
    """A frame's pixels equal the true orthophoto sampled through the true pose."""
    import rasterio
    from PIL import Image

    s = read_survey(sim_exact / "before")
    pose: Pose = s.poses()[1]
    img = np.asarray(Image.open(s.exposures[1].path), dtype=float).mean(axis=2)
    with rasterio.open(sim_exact / "truth" / "before_ortho.tif") as ds:
        ortho = ds.read().mean(axis=0)
        inv = ~ds.transform
    v, u = np.mgrid[100:300:7, 100:430:7]
    pts = ground_points(pose, s.camera, GroundPlane(s.ground_z), u.ravel().astype(float), v.ravel().astype(float))
    col, row = inv @ (pts[:, 0], pts[:, 1])
    ref = ortho[np.floor(row).astype(int), np.floor(col).astype(int)]
    got = img[v.ravel(), u.ravel()]
    assert np.corrcoef(ref, got)[0, 1] > 0.85


def test_cli_bad_folder_one_line(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
