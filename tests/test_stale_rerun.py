"""A rerun reuses exactly the steps whose inputs did not change: the content of the survey
folders, the settings each step uses, and the version of the code (issue 39)."""

from __future__ import annotations

import json
import logging
import shutil
import warnings
from dataclasses import asdict, replace
from pathlib import Path

import pytest

import waterway_gui
from waterway_gui.core import pipeline
from waterway_gui.core.errors import InputError, WaterwayWarning
from waterway_gui.core.pipeline import RunConfig, run_pipeline
from waterway_gui.core.runfolder import RunFolder
from waterway_gui.core.sim.simulate import SimConfig, simulate

STEPS = ("refine", "dom", "detect")


@pytest.fixture(scope="module")
def tiny_pair(tmp_path_factory) -> Path:
    """A 2 strips x 3 frames simulated pair of small frames (a run takes about 2 s)."""
    out = tmp_path_factory.mktemp("stale_pair")
    simulate(out, SimConfig(n_strips=2, frames_per_strip=3, scale=0.08, seed=3))
    return out


@pytest.fixture(scope="module")
def base_run(tiny_pair, tmp_path_factory) -> Path:
    """One finished run of the tiny pair (refine, dom, detect); tests work on copies."""
    out = tmp_path_factory.mktemp("stale_run") / "run"
    _run(_config(tiny_pair, out))
    return out


def _config(pair: Path, out: Path, **kw) -> RunConfig:
    return RunConfig(before=str(pair / "before"), after=str(pair / "after"), out=str(out), workers=1, **kw)


def _run(cfg: RunConfig) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        return run_pipeline(cfg, steps=STEPS)


def _rerun(base: Path, tmp_path: Path, pair: Path, **kw) -> tuple[dict, RunConfig]:
    """The run folder ``base`` copied and run again with the configuration changed by ``kw``."""
    out = tmp_path / "run"
    shutil.copytree(base, out)
    cfg = _config(pair, out, **kw)
    return _run(cfg), cfg


def _rerun_steps(doc: dict) -> list[str]:
    return [s for s in STEPS if s not in doc["reused_steps"]]


def test_nothing_changed_reuses_every_step(base_run, tiny_pair, tmp_path):
    doc, _ = _rerun(base_run, tmp_path, tiny_pair)
    assert doc["reused_steps"] == list(STEPS)


def test_a_deleted_or_replaced_frame_reruns_every_step(tiny_pair, tmp_path, caplog):
    """The survey folder at the same path: its content, not its path, is fingerprinted. A frame
    deleted: every step reruns and the summary counts one frame less; a frame replaced in place
    (same name, a new modification time: copied again from the card): every step reruns."""
    import os

    pair = tmp_path / "pair"
    for epoch in ("before", "after"):
        shutil.copytree(tiny_pair / epoch, pair / epoch)
    cfg = _config(pair, tmp_path / "run")
    assert _run(cfg)["figures"]["before_frames"] == 6
    sorted((pair / "before").glob("*.JPG"))[-1].unlink()
    with caplog.at_level(logging.INFO, logger="waterway_gui.core.pipeline"):
        doc = _run(cfg)
    assert doc["reused_steps"] == []
    assert doc["figures"]["before_frames"] == 5
    assert "rerunning step refine: its surveys changed" in caplog.text
    frame = sorted((pair / "after").glob("*.JPG"))[0]
    st = frame.stat()
    os.utime(frame, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert _run(cfg)["reused_steps"] == []
    assert _run(cfg)["reused_steps"] == list(STEPS)


def test_an_ekf_setting_reruns_the_refinement_and_everything_after(base_run, tiny_pair, tmp_path):
    cfg = _config(tiny_pair, base_run)
    doc, cfg = _rerun(base_run, tmp_path, tiny_pair, ekf=replace(cfg.ekf, noise_pos=0.5))
    assert _rerun_steps(doc) == list(STEPS)
    assert doc["parameters"]["ekf"]["noise_pos"] == 0.5


def test_a_mosaic_setting_reuses_the_refinement_and_reruns_the_doms(base_run, tiny_pair, tmp_path):
    cfg = _config(tiny_pair, base_run)
    doc, _ = _rerun(base_run, tmp_path, tiny_pair, mosaic=replace(cfg.mosaic, feather_px=2.0))
    assert doc["reused_steps"] == ["refine"]
    assert doc["parameters"]["mosaic"]["feather_px"] == 2.0


def test_a_change_option_reruns_the_detection_alone(base_run, tiny_pair, tmp_path):
    cfg = _config(tiny_pair, base_run)
    doc, _ = _rerun(base_run, tmp_path, tiny_pair, change=replace(cfg.change, min_area_m2=9.0))
    assert doc["reused_steps"] == ["refine", "dom"]


@pytest.mark.parametrize("tree, key, value", [("match", "ratio", 0.7), ("robust", "min_inliers", 10)])
def test_a_match_or_robust_setting_reaches_the_refinement_and_reruns_it(base_run, tiny_pair, tmp_path,
                                                                       monkeypatch, tree, key, value):
    """MatchOptions and RobustSettings are fields of the run's tree: refine_epoch receives the
    run's own, run.json records them and a changed one (set, or a new default in a new version:
    the fingerprint holds every value, not the ones set) reruns the refinement and all after it."""
    from waterway_gui.core.refine import epoch

    seen = []
    real = epoch.refine_epoch

    def spy(*args, **kw):
        seen.append(kw[tree])
        return real(*args, **kw)

    monkeypatch.setattr(pipeline, "refine_epoch", spy)
    cfg = _config(tiny_pair, base_run)
    doc, _ = _rerun(base_run, tmp_path, tiny_pair, **{tree: replace(getattr(cfg, tree), **{key: value})})
    assert _rerun_steps(doc) == list(STEPS)
    assert doc["parameters"][tree][key] == value
    assert seen and all(getattr(s, key) == value for s in seen)


def test_a_new_software_version_reruns_every_step(base_run, tiny_pair, tmp_path, monkeypatch):
    monkeypatch.setattr(waterway_gui, "__version__", waterway_gui.__version__ + ".post1")
    doc, _ = _rerun(base_run, tmp_path, tiny_pair)
    assert doc["reused_steps"] == []


def test_a_new_version_of_the_dom_code_reruns_the_doms_and_the_detection(base_run, tiny_pair, tmp_path,
                                                                         monkeypatch):
    monkeypatch.setitem(pipeline.STEP_CODE_VERSIONS, "dom", pipeline.STEP_CODE_VERSIONS["dom"] + 1)
    doc, _ = _rerun(base_run, tmp_path, tiny_pair)
    assert doc["reused_steps"] == ["refine"]


def test_a_dom_run_alone_after_a_new_refinement_is_redone(base_run, tiny_pair, tmp_path):
    """The DOM step's key holds the refinement's: refine rerun in one invocation and dom in the
    next does not keep DOMs of the old refined POS."""
    out = tmp_path / "run"
    shutil.copytree(base_run, out)
    cfg = _config(tiny_pair, out)
    cfg = replace(cfg, ekf=replace(cfg.ekf, tie_sigma_px=0.7))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        run_pipeline(cfg, steps=("refine",))
        assert run_pipeline(cfg, steps=("dom",))["reused_steps"] == []


def test_run_json_records_the_whole_tree_and_rebuilds_the_configuration(base_run, tiny_pair):
    """Nested settings, tuples and the EKF's infinite correlation times survive the JSON; an
    older run.json without the nested settings rebuilds with their defaults."""
    text = RunFolder(base_run).run_json.read_text()
    assert '"tau_s": Infinity' in text
    params = json.loads(text)["parameters"]
    for key in ("ekf", "mosaic", "change", "robust", "match"):
        assert isinstance(params[key], dict), key
    cfg = RunConfig.from_dict(params)
    expect = _config(tiny_pair, base_run)
    assert cfg == replace(expect, before=str(Path(expect.before).resolve()), after=str(Path(expect.after).resolve()))
    assert cfg.ekf.tau_s == float("inf") and cfg.mosaic.overviews == (2, 4, 8, 16, 32)
    older = {k: v for k, v in params.items() if k not in ("ekf", "mosaic", "robust", "match")}
    assert asdict(RunConfig.from_dict(older)) == asdict(cfg)


def test_a_settings_file_of_the_same_shape_is_checked_key_by_key():
    data = {"before": "b", "after": None, "out": "o", "ekf": {"sweeps": 4, "tau_s": "inf"}}
    cfg = RunConfig.from_dict(data, strict=True)
    assert cfg.ekf.sweeps == 4 and cfg.ekf.tau_s == float("inf")
    with pytest.raises(InputError, match="ekf.sweep"):
        RunConfig.from_dict({**data, "ekf": {"sweep": 4}}, strict=True)
    assert RunConfig.from_dict({**data, "robust": {"max_dim": 800}}, strict=True).robust.max_dim == 800
    assert RunConfig.from_dict({**data, "ekf": {"sweep": 4}}).ekf.sweeps == 12
    with pytest.raises(InputError, match="ekf.sweeps: must be a whole number"):
        RunConfig.from_dict({**data, "ekf": {"sweeps": "4"}}, strict=True)
    with pytest.raises(InputError, match="match.ratio: must be a ratio"):
        RunConfig.from_dict({**data, "match": {"ratio": 1.5}}, strict=True)


def test_config_command_prints_the_effective_tree_and_where_each_value_came_from(base_run, tmp_path, capsys):
    from waterway_gui.cli import main

    run = tmp_path / "run"
    shutil.copytree(base_run, run)
    assert main(["config", str(run)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(ln.startswith("ekf.tau_s = inf") and ln.endswith("# run folder") for ln in lines)
    assert any(ln.startswith("workers = 1") for ln in lines)
    doc = json.loads((run / "run.json").read_text())
    del doc["parameters"]["ekf"]   # as an older version wrote it
    (run / "run.json").write_text(json.dumps(doc))
    assert main(["config", str(run), "--json"]) == 0
    rows = {r["key"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert rows["ekf.sweeps"] == {"key": "ekf.sweeps", "value": 12, "source": "default"}
    assert rows["refine"]["source"] == "run folder"
    assert main(["config"]) == 0
    assert "# default" in capsys.readouterr().out
