"""Campaigns: reaches from a TOML file, each its own run folder, resumed, with one summary table;
a reach that fails is a row with its error and the others still run; a malformed campaign file
is refused naming the file and the key."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from waterway_gui.cli import main
from waterway_gui.core.campaign import SUMMARY, load_campaign
from waterway_gui.core.errors import InputError
from waterway_gui.core.runfolder import RunFolder


def _write(folder: Path, text: str) -> Path:
    path = folder / "campaign.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_campaign_resumes_a_finished_reach_and_reports_a_failed_one(sim_small, pair_run, tmp_path, capsys):
    (tmp_path / "empty_after").mkdir()
    out = tmp_path / "out"
    # Reach "Jiayu" was already run (the shared pair run): the campaign reuses all its steps.
    shutil.copytree(pair_run, out / "Jiayu")
    toml = _write(tmp_path, f"""
title = "Test campaign"
out = "out"
workers = 1

[[reach]]
name = "Jiayu"
before = "{sim_small / 'before'}"
after = "{sim_small / 'after'}"
title = "Test reach"

[[reach]]
name = "Second reach"
before = "{sim_small / 'before'}"
after = "empty_after"
""")
    code = main(["campaign", str(toml)])
    printed = capsys.readouterr().out
    assert code == 1, printed   # one reach failed
    rows = list(csv.DictReader((out / SUMMARY).open(encoding="utf-8")))
    assert [r["reach"] for r in rows] == ["Jiayu", "Second reach"]
    done, failed = rows
    figures = json.loads(RunFolder(pair_run).run_json.read_text())["figures"]
    assert done["status"] == "reused", done
    assert int(done["regions"]) == figures["regions"] > 0
    assert float(done["before_check_p95_px"]) == pytest.approx(figures["before_seam_check"]["p95_px"], abs=0.01)
    assert int(done["before_frames"]) == figures["before_frames"]
    assert failed["status"] == "failed" and "empty_after" in failed["error"]
    assert "Second reach" in printed and "failed" in printed
    assert not RunFolder(out / "Second reach").change_mask.exists()


@pytest.mark.parametrize("body, words", [
    ('out = "x"\n', "no [[reach]]"),
    ('colour = 3\n[[reach]]\nname = "a"\nbefore = "b"\nafter = "b"\n', "unknown key"),
    ('[[reach]]\nname = "a"\nbefore = "b"\n', "'after'"),
    ('[[reach]]\nname = "../up"\nbefore = "b"\nafter = "b"\n', "'name'"),
    ('[[reach]]\nname = "a"\nbefore = "b"\nafter = "b"\nrefine = "magic"\n', "refine"),
    ('[[reach]]\nname = "a"\nbefore = "b"\nafter = "b"\ngsd = "fine"\n', "gsd: must be a number"),
    ('[[reach]]\nname = "a"\nbefore = "b"\nafter = "b"\ndom_compression = "webp"\n', "dom_compression"),
    ('[[reach]]\nname = "a"\nbefore = "b"\nafter = "b"\n[[reach]]\nname = "A"\nbefore = "b"\nafter = "b"\n',
     "used twice"),
    ('workers = 0\n[[reach]]\nname = "a"\nbefore = "b"\nafter = "b"\n', "at least 1"),
    ('[[reach]\nname = "a"\n', "not a valid TOML"),
    ('[[reach]]\nname = "a"\nbefore = "nowhere"\nafter = "b"\n', "does not exist"),
])
def test_malformed_campaign_is_refused_naming_file_and_key(tmp_path, body, words):
    (tmp_path / "b").mkdir()
    path = _write(tmp_path, body)
    with pytest.raises(InputError) as e:
        load_campaign(path)
    assert words in str(e.value)
    assert str(path) in e.value.one_line() or "nowhere" in e.value.one_line()


def test_campaign_paths_are_relative_to_its_file_and_defaults_apply(sim_small, tmp_path):
    shutil.copytree(sim_small / "before", tmp_path / "flights" / "b")
    shutil.copytree(sim_small / "after", tmp_path / "flights" / "a")
    path = _write(tmp_path, """
out = "runs"
scheduler = "tcp://127.0.0.1:8786"
[defaults]
refine = "ba"
gsd = 0.3
dom_compression = "jpeg"
[[reach]]
name = "One"
before = "flights/b"
after = "flights/a"
[[reach]]
name = "Two"
before = "flights/b"
after = "flights/a"
gsd = 0.5
""")
    c = load_campaign(path)
    assert c.out == tmp_path / "runs"
    one, two = c.reaches
    assert Path(one.config.before) == (tmp_path / "flights" / "b").resolve()
    assert one.config.out == str(tmp_path / "runs" / "One")
    assert one.config.refine == two.config.refine == "ba"
    assert (one.config.gsd, two.config.gsd) == (0.3, 0.5)
    assert one.config.dom_compression == two.config.dom_compression == "jpeg"
    assert one.config.scheduler == "tcp://127.0.0.1:8786" and c.compute.scheduler == one.config.scheduler


def test_a_reach_sets_any_setting_of_the_tree_and_a_settings_file_sits_under_the_campaign(tmp_path):
    """[defaults] and a reach hold any subset of the configuration tree (nested tables merged key
    by key); a --config file is under them, the command's flags over them all; the older short
    names (crs, threshold, min_area_m2) are still read; an unknown nested key names the reach."""
    from waterway_gui.core.config import load_config_file

    for name in ("b", "a"):
        (tmp_path / name).mkdir()
    settings = tmp_path / "settings.toml"
    settings.write_text('gsd = 0.2\n[ekf]\nsweeps = 5\nnoise_pos = 0.5\n[match]\nratio = 0.7\n')
    path = _write(tmp_path, """
[defaults.ekf]
sweeps = 6
[[reach]]
name = "One"
before = "b"
after = "a"
crs = 4547
threshold = 12.0
[reach.change]
min_area_m2 = 9.0
[reach.ekf]
tie_sigma_px = 0.7
[[reach]]
name = "Two"
before = "b"
after = "a"
""")
    one, two = load_campaign(path, load_config_file(settings), {"match": {"ratio": 0.6}}).reaches
    assert one.config.gsd == two.config.gsd == 0.2
    assert (one.config.ekf.sweeps, one.config.ekf.noise_pos, one.config.ekf.tie_sigma_px) == (6, 0.5, 0.7)
    assert two.config.ekf.tie_sigma_px == 0.5 and two.config.ekf.sweeps == 6
    assert one.config.match.ratio == two.config.match.ratio == 0.6
    assert (one.config.crs_epsg, one.config.change.threshold, one.config.change.min_area_m2) == (4547, 12.0, 9.0)
    bad = _write(tmp_path, '[[reach]]\nname = "a"\nbefore = "b"\nafter = "a"\n[reach.ekf]\nsweep = 3\n')
    with pytest.raises(InputError, match="reach 'a': ekf.sweep: unknown setting") as e:
        load_campaign(bad)
    assert str(bad) in e.value.one_line()
