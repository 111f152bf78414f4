"""One configuration tree (issue 39, item 1): each dataclass validates itself, a TOML file of any
subset with flags over it, the effective tree with where each value came from, projects storing
a subtree (older files migrated), one place that builds the configuration."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import pytest

from waterway_gui.core.change import ChangeOptions
from waterway_gui.core.config import RunConfig, build_config, load_config_file
from waterway_gui.core.errors import InputError
from waterway_gui.core.georef.matching import MatchOptions
from waterway_gui.core.ortho.mosaic import MosaicOptions
from waterway_gui.core.project import FORMAT_VERSION, Project, ProjectError, load_project
from waterway_gui.core.refine.ekf import EkfSettings
from waterway_gui.core.refine.robust import RobustSettings
from waterway_gui.core.settings import SettingError, describe, leaves

BASE = {"before": "b", "after": None, "out": "o"}


@pytest.mark.parametrize("cls, kw, key", [
    (RunConfig, {**BASE, "refine": "kalman"}, "refine"),
    (RunConfig, {**BASE, "dom_compression": "webp"}, "dom_compression"),
    (RunConfig, {**BASE, "gsd": -1.0}, "gsd"),
    (RunConfig, {**BASE, "workers": 0}, "workers"),
    (EkfSettings, {"gate": 1.5}, "gate"),
    (EkfSettings, {"sweeps": 0}, "sweeps"),
    (RobustSettings, {"min_spread": 2.0}, "min_spread"),
    (MatchOptions, {"ratio": 0.0}, "ratio"),
    (MosaicOptions, {"compression": "webp"}, "compression"),
    (MosaicOptions, {"jpeg_quality": 0}, "jpeg_quality"),
    (ChangeOptions, {"method": "ratio"}, "method"),
    (ChangeOptions, {"threshold": "magic"}, "threshold"),
    (ChangeOptions, {"hysteresis": 0.0}, "hysteresis"),
    (ChangeOptions, {"weights": (0.0, 0.0, 0.0)}, "weights"),
])
def test_each_dataclass_of_the_tree_checks_its_own_values(cls, kw, key):
    """Validated once, where the setting is declared: the run, the campaign, the project and the
    GUI all meet the same check, which names the setting."""
    with pytest.raises(SettingError) as e:
        cls(**kw)
    assert e.value.key == key and isinstance(e.value, InputError)


def test_the_allowed_methods_and_compressions_are_declared_once():
    from waterway_gui.core.change import METHODS as CHANGE_METHODS
    from waterway_gui.core.ortho.mosaic import DOM_COMPRESSIONS
    from waterway_gui.core.refine import METHODS

    by_key = {leaf.key: leaf for leaf in describe(RunConfig)}
    assert by_key["refine"].choices == METHODS
    assert by_key["dom_compression"].choices == by_key["mosaic.compression"].choices == DOM_COMPRESSIONS
    assert set(by_key["change.method"].choices) == set(CHANGE_METHODS)
    with pytest.raises(SettingError, match="DOM compression 'webp' is not one of deflate, jpeg"):
        RunConfig(**BASE, dom_compression="webp")


def test_every_field_of_the_tree_is_described_for_the_forms_and_listed_by_config():
    """describe() (the GUI's page) and leaves() (run.json, config) walk the same tree: a new field
    of any nested dataclass is in both without another edit."""
    cfg = RunConfig(**BASE)
    assert [leaf.key for leaf in describe(RunConfig)] == [k for k, _ in leaves(cfg)]
    for name in ("ekf", "robust", "match", "mosaic", "change"):
        cls = type(getattr(cfg, name))
        assert {f"{name}.{f.name}" for f in fields(cls)} <= {k for k, _ in leaves(cfg)}
    kinds = {leaf.key: leaf.kind for leaf in describe(RunConfig)}
    assert (kinds["ekf.sweeps"], kinds["ekf.adapt"], kinds["refine"], kinds["change.threshold"]) == \
        ("int", "bool", "choice", "float|str")


def test_a_settings_file_of_any_subset_is_checked_naming_the_file_and_the_key(tmp_path):
    good = tmp_path / "s.toml"
    good.write_text('gsd = 0.05\ndem = "dem.tif"\n[ekf]\nsweeps = 4\ntau_s = inf\n[change]\nthreshold = 12\n')
    data = load_config_file(good)
    cfg, sources = build_config([("default", BASE), ("file", data)])
    assert (cfg.gsd, cfg.ekf.sweeps, cfg.change.threshold) == (0.05, 4, 12.0)
    assert cfg.dem == str(tmp_path / "dem.tif")   # relative to the file
    assert sources["ekf.sweeps"] == "file" and sources["ekf.gate"] == "default"
    assert sources["mosaic.gsd"] == "file"         # the mosaic's gsd is the run's
    for body, words in [('[ekf]\nsweep = 4\n', "ekf.sweep: unknown setting"),
                        ('colour = "red"\n', "colour: unknown setting"),
                        ('gsd = "fine"\n', "gsd: must be a number"),
                        ('[match]\nratio = 2.0\n', "match.ratio: must be a ratio"),
                        ('[mosaic]\ngsd = 0.1\n', "mosaic.gsd: set by gsd"),
                        ('gsd = = 1\n', "not a valid TOML")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(body)
        with pytest.raises(InputError) as e:
            load_config_file(bad)
        assert words in str(e.value) and str(bad) in e.value.one_line(), str(e.value)


def test_run_flags_override_the_settings_file(tmp_path):
    """``run --config FILE``: the file under the flags (and --set), each value's source known;
    a flag left out does not override the file with its default."""
    from waterway_gui.cli import build_parser
    from waterway_gui.cli_steps import _run_config

    f = tmp_path / "s.toml"
    f.write_text('refine = "ba"\ngsd = 0.3\n[ekf]\nsweeps = 4\n[change]\nmin_area_m2 = 9.0\nnormalize = false\n')
    args = build_parser().parse_args(["run", "B", "A", "--out", str(tmp_path / "run"), "--config", str(f),
                                      "--gsd", "0.5", "--set", "ekf.sweeps=6", "--set", "match.ratio=0.7",
                                      "--threshold", "otsu"])
    cfg, sources = _run_config(args, args.before, args.after)
    assert (cfg.refine, cfg.gsd, cfg.ekf.sweeps, cfg.match.ratio) == ("ba", 0.5, 6, 0.7)
    assert (cfg.change.min_area_m2, cfg.change.normalize, cfg.change.threshold) == (9.0, False, "otsu")
    assert cfg.resume and cfg.before == "B"
    assert (sources["refine"], sources["gsd"], sources["ekf.sweeps"], sources["datum"]) == \
        ("file", "flag", "flag", "default")


def test_run_refuses_an_unknown_key_of_its_settings_file(tmp_path, capsys):
    from waterway_gui.cli import main

    (tmp_path / "b").mkdir()
    f = tmp_path / "s.toml"
    f.write_text('[change]\nthreshhold = 3\n')
    assert main(["run", str(tmp_path / "b"), "--out", str(tmp_path / "run"), "--config", str(f)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "change.threshhold: unknown setting" in err
    assert not (tmp_path / "run").exists()


def test_config_command_shows_file_flag_and_default(tmp_path, capsys):
    from waterway_gui.cli import main

    f = tmp_path / "s.toml"
    f.write_text('gsd = 0.3\n[robust]\nmin_inliers = 10\n')
    assert main(["config", "--config", str(f), "--refine", "ba", "--set", "change.classes=4", "--json"]) == 0
    rows = {r["key"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert rows["robust.min_inliers"] == {"key": "robust.min_inliers", "value": 10, "source": "file"}
    assert (rows["refine"]["source"], rows["change.classes"]["value"], rows["ekf.sweeps"]["source"]) == \
        ("flag", 4, "default")


V1 = {"format": 1, "name": "Reach 7", "before": "flights/b", "after": "flights/a", "run_dir": "run",
      "refine": "ba", "datum": "gnss", "gsd": 0.08, "dom_compression": "jpeg", "dem": "dem.tif",
      "ground_elevation": None, "aoi": "aoi.geojson", "water_mask": None, "camera": "_W",
      "change_method": "difference", "threshold": 14.5, "weights": [1.0, 2.0, 1.0], "min_area_m2": 4.0,
      "normalize": False, "hysteresis": 0.6, "ignore_shadows": True, "ignore_vegetation": False,
      "auto_water": True, "crs_epsg": 4547, "view": {"mode": "swipe"}}


def test_an_old_project_file_opens_migrated_and_asks_for_the_same_run(tmp_path):
    """A version 1 project (flat fields) opens as a settings subtree (the values that differ from
    the defaults), asks for the run it asked for, and is saved as version 2 that reopens equal."""
    path = tmp_path / "old.wwi"
    path.write_text(json.dumps(V1))
    proj = load_project(path)
    assert proj.settings == {"refine": "ba", "gsd": 0.08, "dom_compression": "jpeg", "camera": "_W", "crs_epsg": 4547,
                             "change": {"threshold": 14.5, "weights": [1.0, 2.0, 1.0], "normalize": False,
                                        "ignore_shadows": True}}
    assert (proj.name, proj.before, proj.run_dir, proj.view) == ("Reach 7", "flights/b", "run", {"mode": "swipe"})
    cfg, sources = proj.run_config()
    assert cfg.before == str(tmp_path / "flights/b") and cfg.out == str(tmp_path / "run")
    assert cfg.dem == str(tmp_path / "dem.tif") and cfg.change.aoi == str(tmp_path / "aoi.geojson")
    assert (cfg.refine, cfg.gsd, cfg.dom_compression, cfg.camera, cfg.crs_epsg) == ("ba", 0.08, "jpeg", "_W", 4547)
    assert (cfg.change.threshold, cfg.change.weights, cfg.change.normalize, cfg.change.ignore_shadows) == \
        (14.5, (1.0, 2.0, 1.0), False, True)
    assert cfg.title == "Reach 7" and sources["change.threshold"] == "project" and sources["datum"] == "default"
    proj.save(path)
    doc = json.loads(path.read_text())
    assert doc["format"] == FORMAT_VERSION and "threshold" not in doc and doc["settings"]["change"]["threshold"] == 14.5
    again = load_project(path)
    assert again.settings == proj.settings and again.run_config()[0] == cfg


@pytest.mark.parametrize("key, value, named", [("refine", "kalman", "'refine'"),
                                               ("change_method", "ratio", "'change_method'"),
                                               ("hysteresis", 5, "'hysteresis'")])
def test_an_old_project_file_with_a_bad_value_names_its_own_field(tmp_path, key, value, named):
    path = tmp_path / "old.wwi"
    path.write_text(json.dumps({**V1, key: value}))
    with pytest.raises(ProjectError) as e:
        load_project(path)
    assert named in str(e.value) and str(path) in e.value.one_line()


@pytest.mark.parametrize("settings, named", [({"ekf": {"sweep": 3}}, "settings.ekf.sweep"),
                                             ({"match": {"ratio": "high"}}, "settings.match.ratio"),
                                             ({"change": {"method": "ratio"}}, "settings.change.method"),
                                             ([], "'settings'")])
def test_a_project_file_with_a_bad_setting_names_it(tmp_path, settings, named):
    path = tmp_path / "p.wwi"
    path.write_text(json.dumps({"format": 2, "before": "b", "settings": settings}))
    with pytest.raises(ProjectError) as e:
        load_project(path)
    assert named in str(e.value) and str(path) in e.value.one_line()


def test_a_project_sets_any_setting_by_its_dotted_name():
    p = Project(before="b")
    p.set("ekf.sweeps", 4)
    p.set("change.weights", (1.0, 2.0, 1.0))
    p.set("refine", "ekf-rts")   # the default: not stored
    assert p.settings == {"ekf": {"sweeps": 4}, "change": {"weights": [1.0, 2.0, 1.0]}}
    assert p.get("change.weights") == (1.0, 2.0, 1.0) and p.get("ekf.gate") == 0.999
    with pytest.raises(SettingError, match="ekf.sweeps"):
        p.set("ekf.sweeps", 0)
    with pytest.raises(SettingError, match="unknown setting"):
        p.set("ekf.sweep", 4)
    p.set("ekf.sweeps", 12)
    assert p.settings == {"change": {"weights": [1.0, 2.0, 1.0]}}


def test_run_json_records_where_the_settings_came_from(sim_small, tmp_path, capsys):
    """A run through the command line: run.json holds the whole tree and each setting's source;
    ``config RUN_DIR`` reads them back ("run folder (flag)")."""
    import warnings

    from waterway_gui.cli import main
    from waterway_gui.core.errors import WaterwayWarning

    f = tmp_path / "s.toml"
    f.write_text('[ekf]\nsweeps = 4\n')
    out = tmp_path / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        assert main(["run", str(sim_small / "before"), "--out", str(out), "--config", str(f), "--workers", "1",
                     "--dom-compression", "jpeg", "-q"]) == 0
    capsys.readouterr()
    doc = json.loads((out / "run.json").read_text())
    assert doc["parameters"]["ekf"]["sweeps"] == 4 and doc["parameters"]["robust"]["min_inliers"] == 12
    assert doc["parameter_sources"]["ekf.sweeps"] == "file"
    assert doc["parameter_sources"]["dom_compression"] == "flag"
    assert main(["config", str(out), "--json"]) == 0
    rows = {r["key"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert rows["ekf.sweeps"]["source"] == "run folder (file)" and rows["ekf.sweeps"]["value"] == 4
    assert rows["ekf.gate"]["source"] == "run folder"


def test_the_benches_and_the_demo_build_the_configuration_in_the_one_place():
    """No RunConfig(...) field by field outside the tree's module and the tests."""
    root = Path(__file__).resolve().parents[1]
    offenders = [str(p.relative_to(root)) for folder in ("waterway_gui", "bench") for p in (root / folder).rglob("*.py")
                 if "RunConfig(" in p.read_text(encoding="utf-8")
                 and p.relative_to(root).as_posix() != "waterway_gui/core/config.py"]
    assert offenders == []


def test_config_command_shows_a_projects_settings(tmp_path, capsys):
    """``config --project P.wwi``: the project's settings and inputs, sources "project", under the
    settings file and the flags."""
    from waterway_gui.cli import main

    path = tmp_path / "old.wwi"
    path.write_text(json.dumps(V1))
    assert main(["config", "--project", str(path), "--set", "gsd=0.1", "--json"]) == 0
    rows = {r["key"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert rows["refine"] == {"key": "refine", "value": "ba", "source": "project"}
    assert rows["before"]["value"] == str(tmp_path / "flights/b") and rows["before"]["source"] == "project"
    assert rows["change.threshold"]["value"] == 14.5 and rows["change.threshold"]["source"] == "project"
    assert (rows["gsd"]["value"], rows["gsd"]["source"]) == (0.1, "flag")
    assert rows["ekf.sweeps"]["source"] == "default"
