"""The single-step commands (refine, ortho, seams, detect, report) take the configuration tree as
``run`` does (issue 39): ``--config FILE`` and ``--set KEY=VALUE`` through the same
``build_config``, the flags over the file; ``config RUN_DIR`` says where each setting came from;
``ortho`` prints the map's verdict as ``run`` and ``refine`` do."""

from __future__ import annotations

import json

import pytest

from waterway_gui import cli_steps
from waterway_gui.cli import build_parser, main


class Reached(Exception):
    """The core function a command calls was reached: what it was called with is in ``.seen``."""

    def __init__(self, **seen) -> None:
        super().__init__("reached")
        self.seen = seen


def _stop():
    """A stand-in for a core function that records its arguments and stops the command."""
    def fake(*args, **kwargs):
        raise Reached(args=args, **kwargs)
    return fake


@pytest.fixture
def settings_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('datum = "gnss"\ndom_compression = "jpeg"\ntitle = "Reach 9"\nground_elevation = 12.5\n'
                 '[ekf]\nsweeps = 4\n[match]\nratio = 0.7\n[mosaic]\nbalance = false\nfeather_px = 3.0\n'
                 '[change]\nmin_area_m2 = 9.0\nnormalize = false\n')
    return f


def _parse(*argv):
    return build_parser().parse_args(list(argv))


def test_refine_takes_its_settings_from_the_file_under_the_flags(tmp_path, settings_file, monkeypatch):
    seen = {}

    def survey_and_ground(args, cfg):
        seen["cfg"] = cfg
        return "survey", [], "ground"

    monkeypatch.setattr(cli_steps, "_survey_and_ground", survey_and_ground)
    monkeypatch.setattr("waterway_gui.core.refine.epoch.refine_epoch", _stop())
    args = _parse("refine", "B", "--out", str(tmp_path / "pos.csv"), "--config", str(settings_file),
                  "--method", "ba", "--set", "robust.min_inliers=10")
    with pytest.raises(Reached) as e:
        cli_steps.cmd_refine(args)
    assert e.value.seen["args"][2:4] == ("ba", "gnss")           # the flag over the default, the file's datum
    assert (e.value.seen["settings"].sweeps, e.value.seen["match"].ratio, e.value.seen["robust"].min_inliers) == \
        (4, 0.7, 10)
    assert seen["cfg"].ground_elevation == 12.5                   # the survey read with the file's ground


def test_ortho_seams_detect_and_report_take_their_settings_from_the_file(tmp_path, settings_file, monkeypatch):
    monkeypatch.setattr(cli_steps, "_survey_and_ground", lambda args, cfg: ("survey", [], "ground"))
    monkeypatch.setattr("waterway_gui.core.ortho.mosaic.survey_mosaic", _stop())
    with pytest.raises(Reached) as e:
        cli_steps.cmd_ortho(_parse("ortho", "B", "--out", str(tmp_path / "dom.tif"), "--config", str(settings_file),
                                   "--gsd", "0.2", "--workers", "1"))
    options = e.value.seen["args"][4]
    assert (options.compression, options.balance, options.feather_px, options.gsd) == ("jpeg", False, 3.0, 0.2)
    assert e.value.seen["compute"].workers == 1

    monkeypatch.setattr("waterway_gui.core.georef.blocks.survey_ties", _stop())
    with pytest.raises(Reached) as e:
        cli_steps.cmd_seams(_parse("seams", "B", "--config", str(settings_file)))
    assert e.value.seen["args"][3].ratio == 0.7

    monkeypatch.setattr("waterway_gui.core.actions.detect", _stop())
    with pytest.raises(Reached) as e:
        cli_steps.cmd_detect(_parse("detect", "b.tif", "a.tif", "--out", str(tmp_path / "d"),
                                    "--config", str(settings_file), "--threshold", "otsu"))
    change = e.value.seen["args"][3]
    assert (change.min_area_m2, change.normalize, change.threshold) == (9.0, False, "otsu")

    from waterway_gui import cli_report

    monkeypatch.setattr("waterway_gui.core.deliver.report.build_report", _stop())
    monkeypatch.setattr(cli_report, "clean_before_writing", lambda *a: None)
    with pytest.raises(Reached) as e:
        cli_report.cmd_report(_parse("report", str(tmp_path), "--config", str(settings_file)))
    assert e.value.seen["title"] == "Reach 9"
    with pytest.raises(Reached) as e:
        cli_report.cmd_report(_parse("report", str(tmp_path), "--config", str(settings_file), "--title", "T"))
    assert e.value.seen["title"] == "T"


def test_a_single_step_refuses_an_unknown_key_of_its_settings_file(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('[mosaic]\nfeather = 3\n')
    (tmp_path / "b").mkdir()
    assert main(["ortho", str(tmp_path / "b"), "--out", str(tmp_path / "dom.tif"), "--config", str(f)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "mosaic.feather: unknown setting" in err


def test_config_of_a_run_folder_says_where_each_setting_came_from(tmp_path, settings_file, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text(json.dumps({
        "parameters": {"before": "b", "after": None, "out": str(run), "gsd": 0.2, "ekf": {"sweeps": 6}},
        "parameter_sources": {"gsd": "flag", "ekf.sweeps": "file"}}))
    assert main(["config", str(run), "--json"]) == 0
    rows = {r["key"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert (rows["gsd"]["source"], rows["ekf.sweeps"]["source"]) == ("run folder (flag)", "run folder (file)")
    assert rows["ekf.sweeps"]["value"] == 6 and rows["match.ratio"]["source"] == "default"
    assert main(["config", str(run), "--config", str(settings_file), "--json"]) == 0
    rows = {r["key"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert (rows["ekf.sweeps"]["value"], rows["ekf.sweeps"]["source"]) == (4, "file")
    assert (rows["match.ratio"]["value"], rows["gsd"]["source"]) == (0.7, "run folder (flag)")


def test_ortho_prints_the_maps_verdict(sim_small, tmp_path, capsys):
    """With the recorded (non-RTK) POS the map is not fit: a warning line names the figure and
    the frames; with the POS refine wrote, the verdict is fit, on one line of its own."""
    before = str(sim_small / "before")
    assert main(["-q", "ortho", before, "--out", str(tmp_path / "raw.tif")]) == 0
    out, err = capsys.readouterr()
    warning = next(line for line in err.splitlines() if line.startswith("warning: map "))
    assert "check points median" in warning and "px" in warning and "frames to blame: DJI_" in warning
    assert main(["-q", "refine", before, "--out", str(tmp_path / "pos.csv")]) == 0
    capsys.readouterr()
    assert main(["-q", "ortho", before, "--pos", str(tmp_path / "pos.csv"), "--out", str(tmp_path / "dom.tif")]) == 0
    out, err = capsys.readouterr()
    assert "warning: map" not in err
    assert "map fit for measurement: check points median" in out
