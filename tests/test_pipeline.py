"""The whole pipeline through the CLI on a small simulated pair."""

import csv
import json

import numpy as np
import rasterio

from waterway_gui.cli import main


def test_run_writes_the_run_folder(sim_small, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(out)])
    assert code == 0
    for name in ("before_pos_refined.csv", "after_pos_refined.csv", "before_ekf.csv", "after_ekf.csv",
                 "before_dom.tif", "after_dom.tif", "change_magnitude.tif", "change_mask.tif",
                 "change_color.tif", "changes.geojson", "changes.csv", "run.json", "report.pdf"):
        assert (out / name).exists(), name
    assert not list(out.glob("*.partial"))
    doc = json.loads((out / "run.json").read_text())
    f = doc["figures"]
    assert f["before_seam_refined"]["p95_px"] < f["before_seam_raw"]["p95_px"]
    with rasterio.open(out / "change_mask.tif") as m:
        assert set(np.unique(m.read(1))) <= {0, 1, 255}
    with rasterio.open(out / "before_dom.tif") as a, rasterio.open(out / "after_dom.tif") as b:
        assert a.transform == b.transform and a.shape == b.shape
    rows = list(csv.DictReader((out / "changes.csv").open()))
    gj = json.loads((out / "changes.geojson").read_text())
    assert len(rows) == len(gj["features"]) == f["regions"]
    assert "changed regions" in capsys.readouterr().out
