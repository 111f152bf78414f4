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


def test_run_with_jpeg_doms_reuses_the_refinement_and_finds_the_same_changes(pair_run, sim_small, tmp_path):
    """``--dom-compression jpeg`` on a finished lossless run: the refinement is reused, the DOMs
    and the co-registered after DOM are redone as JPEG (YCbCr) COGs with the same masks, a
    fraction of the size and within a few DN of the lossless ones, and the changes found on
    them are the lossless run's."""
    import shutil

    from pypdf import PdfReader

    from waterway_gui.core.runfolder import RunFolder

    run = tmp_path / "run"
    shutil.copytree(pair_run, run)
    names = RunFolder(run)
    refined = names.step_doc("refine").read_text()
    dom_key = json.loads(names.step_doc("dom").read_text())["key"]
    assert main(["run", str(sim_small / "before"), str(sim_small / "after"), "--out", str(run),
                 "--title", "Test reach", "--dom-compression", "jpeg"]) == 0
    assert names.step_doc("refine").read_text() == refined, "the refinement does not depend on the DOM storage"
    assert json.loads(names.step_doc("dom").read_text())["key"] != dom_key
    lossless = RunFolder(pair_run)
    for name in ("before_dom.tif", "after_dom.tif", "after_dom_coreg.tif"):
        with rasterio.open(run / name) as j, rasterio.open(pair_run / name) as d:
            assert j.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "YCbCr JPEG", name
            assert d.compression == rasterio.enums.Compression.deflate, name
            assert j.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG", name
            valid, jvalid = d.read_masks(1) > 0, j.read_masks(1) > 0
            if name == "after_dom_coreg.tif":
                # Resampled through a shift field measured on the JPEG DOMs: edges move a little.
                assert (jvalid != valid).mean() < 0.005, name
                valid &= jvalid
            else:
                assert np.array_equal(jvalid, valid), name
            err = np.abs(j.read().astype(int) - d.read().astype(int))[:, valid]
            assert err.mean() < 2.0 and np.percentile(err, 99) < 12, (name, err.mean(), np.percentile(err, 99))
            print(name, f"mean |JPEG - lossless| {err.mean():.2f} DN, p99 {np.percentile(err, 99):.0f}, "
                  f"size {(run / name).stat().st_size / (pair_run / name).stat().st_size:.2f}")
        assert (run / name).stat().st_size < (pair_run / name).stat().st_size / 2, name
    with rasterio.open(names.change_mask) as j, rasterio.open(lossless.change_mask) as d:
        a, b = j.read(1) == 1, d.read(1) == 1
    assert b.sum() > 100
    print(f"changed pixels IoU JPEG vs lossless {(a & b).sum() / (a | b).sum():.3f}")
    assert (a & b).sum() / (a | b).sum() > 0.8, "JPEG DOMs changed what was found"
    doc = json.loads(names.run_json.read_text())
    assert doc["parameters"]["dom_compression"] == "jpeg"
    text = "\n".join(p.extract_text() for p in PdfReader(str(names.report_pdf)).pages)
    assert "JPEG (YCbCr, lossy)" in text
    text = "\n".join(p.extract_text() for p in PdfReader(str(lossless.report_pdf)).pages)
    assert "lossless (DEFLATE)" in text


def test_an_unknown_dom_compression_is_refused_before_any_work(sim_small, tmp_path):
    """From a project file (naming the file and the key) and from a run configuration (before
    the run folder is made)."""
    import pytest

    from waterway_gui.core.errors import InputError
    from waterway_gui.core.pipeline import RunConfig, run_pipeline
    from waterway_gui.core.project import ProjectError, load_project

    path = tmp_path / "p.wwi"
    path.write_text(json.dumps({"format": 1, "before": str(sim_small / "before"), "dom_compression": "webp"}))
    with pytest.raises(ProjectError) as e:
        load_project(path)
    assert "dom_compression" in str(e.value) and str(path) in e.value.one_line()
    out = tmp_path / "run"
    with pytest.raises(InputError, match="DOM compression 'webp'"):
        run_pipeline(RunConfig(before=str(sim_small / "before"), after=None, out=str(out), dom_compression="webp"))
    assert not out.exists()


def test_the_dom_storage_changes_the_dom_key_not_the_refinement_key():
    """Keys are stable for one configuration; the DOMs' compression is the DOM step's input
    alone. (Keys of run folders made before issue 39 held the survey paths, not their content:
    such a folder is redone once.)"""
    from dataclasses import replace

    from waterway_gui.core.pipeline import RunConfig, _step_key

    cfg = RunConfig(before="/surveys/reach7/2026-05", after="/surveys/reach7/2026-09", out="/runs/reach7", gsd=0.05)
    refine, dom = _step_key(cfg, "refine"), _step_key(cfg, "dom")
    assert (_step_key(replace(cfg), "refine"), _step_key(replace(cfg), "dom")) == (refine, dom)
    assert _step_key(replace(cfg, dom_compression="jpeg"), "dom") != dom
    assert _step_key(replace(cfg, dom_compression="jpeg"), "refine") == refine


def test_cli_log_prints_the_end_of_a_step_reported_again_after_another(monkeypatch, capsys):
    """The DOM step reports its first DOM done after the second one: in a log (no terminal) that
    step's 100 % line is printed, not taken for a step just begun and too short to show."""
    from waterway_gui import cli_output

    clock = [0.0]
    monkeypatch.setattr(cli_output.time, "monotonic", lambda: clock[0])
    printer = cli_output.ProgressPrinter(tty=False, interval_s=10.0, quiet_start_s=1.0)
    for t, step, f, msg in [(0, "DOM before", 0.1, "blocks"), (30, "DOM before", 0.95, "composed"),
                            (31, "DOM after", 0.1, "blocks"), (70, "DOM after", 1.0, "mosaic written"),
                            (70.2, "DOM before", 0.97, "waiting"), (70.5, "DOM before", 1.0, "mosaic written")]:
        clock[0] = t
        printer(step, f, msg)
    lines = capsys.readouterr().err.splitlines()
    assert any("DOM after: 100% mosaic written" in x for x in lines)
    assert lines[-1].endswith("DOM before: 100% mosaic written")
    # The same step begun anew (a campaign's next reach) starts its clock again: a short one
    # prints nothing, as any step shorter than quiet_start_s.
    for t, f in [(200, 0.1), (200.4, 1.0)]:
        clock[0] = t
        printer("DOM before", f, "again")
    assert capsys.readouterr().err == ""
