"""An inspector's own survey without the command line: the New inspection dialog reads the
flights, shows what they hold and what is wrong, and runs a single flight (DOM, seams, survey
report) or a pair. Screenshots of each step go to $WATERWAY_SCREENSHOTS (docs/ when the README's
pictures are remade), else to the test's temporary folder."""

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import rasterio

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


from waterway_gui.core.georef.intake import (  # noqa: E402
    default_run_folder,
    on_removable_media,
    summarize_survey,
)
from waterway_gui.core.project import load_project  # noqa: E402
from waterway_gui.core.survey.reader import read_survey  # noqa: E402


def _shots(tmp_path) -> Path:
    out = Path(os.environ.get("WATERWAY_SCREENSHOTS") or tmp_path)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _save(widget, path: Path) -> Path:
    assert widget.grab().save(str(path)), path
    return path


def _not_blank(path: Path) -> float:
    """Standard deviation of a screenshot's grey values (a blank window gives ~0)."""
    from PIL import Image

    return float(np.asarray(Image.open(path).convert("L"), dtype=float).std())


def test_summary_of_a_flight_matches_an_independent_read(sim_small):
    """Image count, strips, camera and where its intrinsics came from, as the survey reader and
    the simulator's truth give them."""
    s = summarize_survey(sim_small / "before")
    truth = json.loads((sim_small / "truth" / "scene.json").read_text())
    survey = read_survey(sim_small / "before")
    assert s.usable and s.error is None
    assert s.images == truth["epochs"]["before"]["frames"] == len(survey.exposures)
    assert s.strips == len({x.strip for x in survey.exposures}) > 1
    assert s.camera.startswith("DJI") and "XMP" in s.intrinsics_from
    assert s.height_above_ground_m == pytest.approx(truth["config"]["altitude"], abs=10)
    assert s.gsd_m == pytest.approx(truth["config"]["altitude"] / survey.camera.fx, rel=0.1)


def test_summary_of_a_bad_folder_names_the_problem(tmp_path):
    (tmp_path / "broken.jpg").write_bytes(b"\xff\xd8\xff\xe0not a jpeg")
    s = summarize_survey(tmp_path)
    assert not s.usable and s.error and str(tmp_path) in s.error
    assert not summarize_survey(tmp_path / "missing").usable


def test_outputs_never_go_to_a_memory_card_by_default(tmp_path):
    assert on_removable_media("/media/inspector/DJI_SD/DCIM/100MEDIA")
    assert on_removable_media("/Volumes/DJI/DCIM")
    assert not on_removable_media(tmp_path)
    card = default_run_folder("/media/inspector/DJI_SD/DCIM/100MEDIA", None, tmp_path / "Documents")
    assert card == tmp_path / "Documents" / "Waterway Inspector" / "100MEDIA_run"
    assert default_run_folder(tmp_path / "flights" / "before") == tmp_path / "flights" / "before_run"
    assert default_run_folder(tmp_path / "b", tmp_path / "p" / "reach.wwi") == tmp_path / "p" / "reach_run"


def test_dialog_shows_a_bad_flight_and_refuses_to_run(qtbot, window, tmp_path, sim_small):
    bad = tmp_path / "card"
    bad.mkdir()
    (bad / "DJI_0001.JPG").write_bytes(b"\xff\xd8\xff\xe0truncated")
    dlg = window.new_inspection()
    dlg.folders["before"].edit.setText(str(sim_small / "before"))
    dlg.folders["after"].edit.setText(str(bad))
    dlg.inspect("before")
    dlg.inspect("after")
    assert dlg.wait_ready()
    _save(dlg, _shots(tmp_path) / "new-inspection-problem.png")
    ok, why = dlg.can_run()
    assert not ok and "after" in why
    assert "cannot be used" in dlg.messages.toPlainText() and "card" in dlg.messages.toPlainText()
    assert dlg.table.item(0, 0).text() == str(summarize_survey(sim_small / "before").images)
    dlg.reject()


def test_single_flight_goes_from_folder_to_dom_and_report(qtbot, window, tmp_path, sim_small):
    """Steps: the dialog with the flight read, then the window with the DOM; the run folder holds
    the DOM (a georeferenced GeoTIFF, stored as JPEG as the dialog was told), the survey report
    and the project file."""
    shots = _shots(tmp_path)
    before = tmp_path / "flights" / "reach7"
    shutil.copytree(sim_small / "before", before)
    dlg = window.new_inspection()
    dlg.name.setText("Reach 7 baseline")
    dlg.folders["before"].edit.setText(str(before))
    dlg.inspect("before")
    assert dlg.wait_ready()
    assert dlg.out.text() == str(tmp_path / "flights" / "reach7_run")
    assert dlg.can_run() == (True, "")
    assert "DJI" in dlg.table.item(2, 0).text()
    assert dlg.dom_compression.currentData() == "deflate"
    dlg.dom_compression.setCurrentIndex(dlg.dom_compression.findData("jpeg"))
    _save(dlg, shots / "new-inspection-1-single-flight.png")
    with qtbot.waitSignal(window.run_loaded, timeout=300000):
        dlg.accept()
    run = tmp_path / "flights" / "reach7_run"
    doc = json.loads((run / "run.json").read_text())
    assert doc["parameters"]["after"] is None and "regions" not in doc["figures"]
    assert doc["figures"]["before_seam_check"]["p95_px"] < 1.5
    with rasterio.open(run / "before_dom.tif") as ds:
        assert ds.crs.to_epsg() == doc["crs_epsg"] and ds.count >= 3
        assert (ds.read_masks(1) > 0).mean() > 0.3
        assert ds.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"] == "YCbCr JPEG"
    assert not (run / "after_dom.tif").exists() and not (run / "change_mask.tif").exists()
    from pypdf import PdfReader

    text = " ".join(p.extract_text() for p in PdfReader(run / "report.pdf").pages)
    assert "Survey report: Reach 7 baseline" in text and "check points" in text
    assert "JPEG (YCbCr, lossy)" in text
    proj = load_project(run / "Reach 7 baseline.wwi")
    assert proj.before == str(before) and not proj.after and proj.run_dir == str(run)
    assert proj.get("dom_compression") == "jpeg"
    assert window.data.before is not None and window.data.after is None
    shot = _save(window, shots / "new-inspection-2-single-flight-dom.png")
    assert _not_blank(shot) > 10
    # The map's right-click menu: zoom to a layer, copy the coordinate (not pyqtgraph's FFT menu).
    b = window.data.before.bounds
    e, n = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2
    menu = window.map.context_menu(e, n)
    texts = [a.text() for a in menu.actions()]
    assert "Zoom to the before DOM" in texts and not any("FFT" in t or "Transforms" in t for t in texts)
    window.map.vb.setRange(xRange=(b[0], b[0] + 10), yRange=(b[1], b[1] + 10), padding=0)
    next(a for a in menu.actions() if a.text() == "Zoom to full extent").trigger()
    (x0, x1), (y0, y1) = window.map.vb.viewRange()
    assert x0 <= b[0] + 1 and x1 >= b[2] - 1 and y0 <= b[1] + 1 and y1 >= b[3] - 1
    next(a for a in menu.actions() if a.text().startswith("Copy coordinate")).trigger()
    from PySide6.QtGui import QGuiApplication

    copied = QGuiApplication.clipboard().text()
    assert f"EPSG:{doc['crs_epsg']}" in copied and f"{e:.2f}" in copied
    from waterway_gui.core.survey.geodesy import WorkingCRS

    lat, lon = WorkingCRS(doc["crs_epsg"]).to_geographic(e, n)
    assert f"{float(lat):.7f}" in copied


def test_dropping_flight_folders_starts_a_new_inspection(qtbot, window, sim_small):
    window.files.open_dropped([sim_small / "before", sim_small / "after"])
    dlg = window._new_dialog
    assert dlg.isVisible() and dlg.wait_ready()
    assert dlg.folders["after"].text() == str(sim_small / "after") and dlg.can_run()[0]
    dlg.reject()


def test_reviewer_name_is_a_setting_with_the_login_name_as_default(window):
    import getpass

    assert window.review.reviewer() == getpass.getuser()
    window.review.set_reviewer(name="  L. Wei ")
    assert window.review.reviewer() == "L. Wei"


def test_single_flight_command_and_a_pair_folder_is_refused(tmp_path, sim_small, capsys, monkeypatch):
    from waterway_gui.cli import main
    from waterway_gui.cli_output import PRINTER

    # The log leaves out steps shorter than a second; this small survey's DOM step can be one.
    monkeypatch.setattr(PRINTER, "quiet_start_s", 0.0)
    out = tmp_path / "run"
    assert main(["run", str(sim_small / "before"), "--out", str(out), "--title", "Baseline"]) == 0
    assert (out / "before_dom.tif").exists() and (out / "report.pdf").exists()
    first = capsys.readouterr()
    assert "before: check points" in first.out
    # Not a terminal: plain progress lines ("HH:MM:SS step: NN% message") for a log file.
    lines = [ln for ln in first.err.splitlines() if "%" in ln]
    assert len(lines) >= 4 and any("DOM before" in ln for ln in lines) and "\r" not in first.err
    assert main(["run", str(sim_small / "before"), "--out", str(out), "-q"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["run", str(sim_small / "before"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "reusing step refine" in err and "reusing step dom" in err
    (out / "after_dom.tif").write_bytes(b"")   # as if the folder held a pair's run
    assert main(["run", str(sim_small / "before"), "--out", str(out)]) == 2
    assert "its own run folder" in capsys.readouterr().err


def _multi_sensor_folder(src: Path, dst: Path) -> list[str]:
    """A DJI M3T-like folder: every wide frame ``*_W.JPG`` beside a thermal ``*_T.JPG`` of another
    size with the same EXIF GPS and XMP attitude (as the drone writes one exposure per sensor)."""
    from PIL import Image

    dst.mkdir()
    wide = []
    for f in sorted(src.glob("*.JPG")):
        shutil.copy(f, dst / f.name)
        wide.append(f.name)
        with Image.open(f) as im:
            im.resize((320, 256)).save(dst / f.name.replace("_W.JPG", "_T.JPG"), exif=im.info["exif"],
                                       xmp=im.info.get("xmp"))
    return wide


def test_a_multi_sensor_folder_maps_the_wide_camera_or_the_one_asked_for(tmp_path, sim_small, capsys):
    from waterway_gui.cli import main
    from waterway_gui.core.errors import WaterwayWarning

    folder = tmp_path / "m3t"
    wide = _multi_sensor_folder(sim_small / "before", folder)
    assert all(n.endswith("_W.JPG") for n in wide)
    with pytest.warns(WaterwayWarning, match="DJI wide camera"):
        s = read_survey(folder)
    assert sorted(x.name for x in s.exposures) == wide and (s.camera.width, s.camera.height) != (320, 256)
    assert len(s.skipped) == len(wide)
    thermal = read_survey(folder, camera="*_T.JPG")
    assert thermal.camera.width == 320 and len(thermal.exposures) == len(wide)
    with pytest.raises(Exception, match="no image name matches"):
        read_survey(folder, camera="_Z")
    summary = summarize_survey(folder)
    assert summary.usable and summary.images == len(wide) and any("wide camera" in w for w in summary.warnings)
    assert main(["info", str(folder), "--camera", "_T", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["camera"]["width"] == 320 and len(info["images"]) == len(wide)


def test_closing_with_unsaved_changes_asks_and_cancel_keeps_the_window(qtbot, window, tmp_path, monkeypatch):
    from PySide6.QtWidgets import QApplication, QMessageBox

    asked = []
    monkeypatch.setattr(QApplication, "platformName", staticmethod(lambda: "xcb"))   # as on a desktop
    monkeypatch.setattr(QMessageBox, "question", staticmethod(lambda *a, **k: asked.append(a[2]) or QMessageBox.Cancel))
    window.project.path = str(tmp_path / "reach.wwi")
    window.choose_crs(code=4547)
    assert window.dirty and not window.files.ask_to_save() and "unsaved changes" in asked[0]
    monkeypatch.setattr(QMessageBox, "question", staticmethod(lambda *a, **k: QMessageBox.Save))
    assert window.files.ask_to_save() and not window.dirty
    assert load_project(tmp_path / "reach.wwi").get("crs_epsg") == 4547


def test_the_command_line_runs_without_qt_and_the_gui_says_what_to_install(tmp_path, sim_small):
    """The desktop application is the optional extra [gui]: without Qt, waterway-inspect works
    and waterway-gui names the missing package and the install command in one line."""
    import subprocess
    import sys

    block = "import sys; sys.modules['PySide6'] = None; sys.modules['pyqtgraph'] = None; "
    p = subprocess.run([sys.executable, "-c", block + "from waterway_gui.cli import main; "
                        f"sys.exit(main(['info', {str(sim_small / 'before')!r}]))"], capture_output=True, text=True)
    assert p.returncode == 0 and "images" in p.stdout, p.stderr
    p = subprocess.run([sys.executable, "-c", block + "from waterway_gui.gui_main import main; sys.exit(main())"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "waterway-gui[gui]" in p.stderr, p.stderr
