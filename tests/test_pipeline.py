"""The whole pipeline through the CLI on a small simulated pair."""

import csv
import json

import numpy as np
import rasterio

from waterway_gui.cli import main


def test_run_writes_the_run_folder(pair_run):
    out = pair_run
    for name in ("before_pos_refined.csv", "after_pos_refined.csv", "before_ekf.csv", "after_ekf.csv",
                 "before_dom.tif", "after_dom.tif", "change_magnitude.tif", "change_mask.tif",
                 "change_color.tif", "changes.geojson", "changes.csv", "run.json", "report.pdf"):
        assert (out / name).exists(), name
    assert not list(out.glob("*.partial"))
    doc = json.loads((out / "run.json").read_text())
    f = doc["figures"]
    assert f["before_seam_refined"]["p95_px"] < f["before_seam_raw"]["p95_px"]
    for epoch in ("before", "after"):
        check = f[f"{epoch}_seam_check"]
        assert check["count"] > 50 and check["p95_px"] < 2.0, check
        assert check["flagged"] == [] and check["unverified"] == []
        with open(out / f"{epoch}_ekf.csv", newline="") as fh:
            table = list(csv.DictReader(fh))
        assert {r["check"] for r in table} == {"ok"} and all(float(r["check_px"]) < 2.0 for r in table)
    with rasterio.open(out / "change_mask.tif") as m:
        assert set(np.unique(m.read(1))) <= {0, 1, 255}
    with rasterio.open(out / "before_dom.tif") as a, rasterio.open(out / "after_dom.tif") as b:
        assert a.transform == b.transform and a.shape == b.shape
    rows = list(csv.DictReader((out / "changes.csv").open()))
    gj = json.loads((out / "changes.geojson").read_text())
    assert len(rows) == len(gj["features"]) == f["regions"]
    printed = (out.parent / "stdout.txt").read_text()
    assert "changed regions" in printed and "check points (never used by the solver)" in printed


def test_run_takes_each_flights_pos_table_and_the_ground_elevation(sim_small, tmp_path):
    """``run --before-pos/--after-pos`` read the flights' POS from tables (here the simulator's
    true poses, written as a POS CSV), ``--ground-elevation`` the water level: with true poses and
    no refinement the seams measured on the raw POS are already sub-pixel (the images' own
    metadata gives about 20 px), and run.json records both."""
    from waterway_gui.core.survey.pos import POS_COLUMNS

    tables = {}
    for epoch in ("before", "after"):
        path = tmp_path / f"{epoch}_true.csv"
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(POS_COLUMNS[:7])
            for r in json.loads((sim_small / "truth" / f"{epoch}_poses.json").read_text()):
                t = r["true"]
                w.writerow([r["recorded"]["image"], t["lat"], t["lon"], t["z"], t["yaw"], t["pitch"], t["roll"]])
        tables[epoch] = path
    ground = json.loads((sim_small / "truth" / "scene.json").read_text()).get("ground_z", 22.0)
    out = tmp_path / "run"
    assert main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(out), "--refine", "none",
                 "--before-pos", str(tables["before"]), "--after-pos", str(tables["after"]),
                 "--ground-elevation", str(ground)]) == 0
    doc = json.loads((out / "run.json").read_text())
    for epoch in ("before", "after"):
        raw = doc["figures"][f"{epoch}_seam_raw"]
        assert raw["p95_px"] < 1.5, raw
        assert doc["parameters"][f"{epoch}_pos"] == str(tables[epoch].resolve())
    assert doc["parameters"]["ground_elevation"] == ground
    # A missing table is one clear line, exit 2, before any work.
    assert main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(tmp_path / "r2"),
                 "--before-pos", str(tmp_path / "missing.csv")]) == 2
