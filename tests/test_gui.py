"""The desktop application, built for real with pytest-qt (offscreen)."""

import os
import time

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QTimer  # noqa: E402

from waterway_gui.core.project import Project  # noqa: E402


@pytest.fixture(scope="module")
def run_dir(pair_run, tmp_path_factory):
    """A copy of the shared run of the small pair (the GUI tests re-threshold and review it)."""
    import shutil

    out = tmp_path_factory.mktemp("gui_run") / "run"
    shutil.copytree(pair_run, out)
    return out


def _open(qtbot, window, run_dir):
    with qtbot.waitSignal(window.run_loaded, timeout=60000):
        window.files.open_path(run_dir)
    return window.data


class BusyTicks:
    """Counts ticks of a 20 ms timer that the GUI thread handled while a worker was running, and
    the largest interval between ticks (how long the event loop was held up: a figure)."""

    def __init__(self, window):
        self.window = window
        self.timer = QTimer()
        self.timer.setInterval(20)
        self.busy_ticks = 0
        self.max_gap = 0.0
        self.last = time.perf_counter()
        self.worker_threads = set()
        self.timer.timeout.connect(self.tick)
        self.timer.start()

    def tick(self):
        now = time.perf_counter()
        self.max_gap, self.last = max(self.max_gap, now - self.last), now
        if self.window.tasks.busy():
            self.busy_ticks += 1
            self.worker_threads.add(self.window.tasks.worker)


def test_run_pipeline_in_worker_keeps_the_window_handling_events(qtbot, window, sim_small, tmp_path):
    """The pipeline runs in a worker thread and the GUI thread keeps handling events meanwhile.

    How long the event loop stalls is measured and printed, not asserted: it depends on the
    machine's load (bench/gui_responsiveness.py gives the figures).
    """
    from .test_new_inspection import _not_blank, _save, _shots

    shots = _shots(tmp_path)
    dlg = window.new_inspection()     # the pair goes through the New inspection dialog
    for epoch in ("before", "after"):
        dlg.folders[epoch].edit.setText(str(sim_small / epoch))
        dlg.inspect(epoch)
    dlg.out.edit.setText(str(tmp_path / "run"))
    assert dlg.wait_ready() and dlg.can_run() == (True, "")
    assert dlg.table.item(0, 1).text() == dlg.table.item(0, 0).text() != ""
    _save(dlg, shots / "new-inspection-3-pair.png")
    meter = BusyTicks(window)
    try:
        with qtbot.waitSignal(window.run_loaded, timeout=300000):
            dlg.accept()
    finally:
        meter.timer.stop()
    assert (tmp_path / "run" / "change_mask.tif").exists() and (tmp_path / "run" / "report.pdf").exists()
    assert window.data is not None and window.data.after is not None
    assert _not_blank(_save(window, shots / "new-inspection-4-pair-change-map.png")) > 10
    print(f"largest event-loop gap during the run: {1000 * meter.max_gap:.0f} ms "
          f"({meter.busy_ticks} timer ticks handled while the worker ran)")
    assert meter.busy_ticks >= 10, "the GUI thread must keep running its event loop during the run"
    assert all(w is not None for w in meter.worker_threads)
    assert not window.tasks.busy()


def test_threshold_slider_recolours_and_recounts(qtbot, window, run_dir):
    data = _open(qtbot, window, run_dir)
    pane = window.change
    low = float(np.percentile(window.map.d8[data.mask_valid], 97))
    pane.slider.setSliderDown(True)
    pane.slider.setValue(int(low * 10))
    lut_low = window.map.lut.copy()
    count_low = pane.count.text()
    shown_low = (lut_low[window.map.d8][..., 3] > 0).sum()
    pane.slider.setValue(int((low + 40) * 10))
    shown_high = (window.map.lut[window.map.d8][..., 3] > 0).sum()
    assert shown_low > shown_high, "raising the threshold must colour fewer pixels"
    assert pane.count.text() != count_low or shown_low != shown_high
    with qtbot.waitSignal(window.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
        pane.slider.setSliderDown(False)
        pane.slider.sliderReleased.emit()
    import rasterio

    with rasterio.open(run_dir / "change_mask.tif") as m:
        changed = (m.read(1) == 1).sum()
    with rasterio.open(run_dir / "change_magnitude.tif") as d:
        assert changed <= (d.read(1) > low + 40).sum()
    assert pane.table.rowCount() == len(window.data.regions)


def test_swipe_divider_switches_sides(qtbot, window, run_dir):
    data = _open(qtbot, window, run_dir)
    window.change.set_mode("swipe")
    b, a = data.before, data.after
    x_mid = (b.bounds[0] + b.bounds[2]) / 2
    window.map.divider.setValue(x_mid)
    img = window.map.composed()
    col = window.map.divider_column(b)
    rows = np.nonzero(b.valid[:, col - 5] & a.valid[:, col - 5] & b.valid[:, col + 5] & a.valid[:, col + 5])[0]
    assert len(rows) > 10
    differs = np.any(b.data[rows, col - 5] != a.data[rows, col - 5], axis=-1)
    assert differs.mean() > 0.5
    assert np.array_equal(img[rows, col - 5, :3], b.data[rows, col - 5, :3])
    assert np.array_equal(img[rows, col + 5, :3], a.data[rows, col + 5, :3])
    window.map.divider.setValue(x_mid + 10 * b.pixel)
    img2 = window.map.composed()
    assert np.array_equal(img2[rows, col + 5, :3], b.data[rows, col + 5, :3])


def test_cancel_stops_and_leaves_no_partial_output(qtbot, window, sim_small, tmp_path):
    out = tmp_path / "run"
    window.project = Project(before=str(sim_small / "before"), after=str(sim_small / "after"), run_dir=str(out))
    started = []
    window.run_steps(("refine", "dom", "detect"))
    window.tasks.worker.progressed.connect(lambda step, f, m: started.append(step))
    qtbot.waitUntil(lambda: any(s.startswith("ties") for s in started), timeout=60000)
    t0 = time.perf_counter()
    with qtbot.waitSignal(window.tasks.worker.cancelled, timeout=30000):
        window.progress.button.click()
        assert window.progress.button.text().startswith("Cancelling")
    print(f"cancel took {time.perf_counter() - t0:.2f} s")
    assert not list(out.glob("*.partial")) and not list(out.glob(".*.partial"))
    assert not (out / "before_dom.tif").exists()
    assert window.progress.button.text() == "Cancel"


def test_selecting_an_exposure_highlights_it(qtbot, window, run_dir):
    _open(qtbot, window, run_dir)
    window.flight.selected.emit("before", 3)
    assert window.residuals.highlighted() == 3
    xs, ys = window.map.highlight.getData()
    assert xs is not None and len(xs) > 3
    assert "#4" in window.residuals.info.text()  # exposures numbered from 1, as flown


def test_screenshot_shows_the_map(qtbot, window, run_dir, tmp_path):
    _open(qtbot, window, run_dir)
    qtbot.wait(300)
    path = tmp_path / "shot.png"
    assert window.grab().save(str(path))
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB"))
    assert img.shape[0] >= 700
    centre = img[img.shape[0] // 3: 2 * img.shape[0] // 3, img.shape[1] // 3: 2 * img.shape[1] // 3]
    assert centre.std() > 10, "the map area must show imagery, not an empty canvas"


def test_bad_run_folder_is_a_dialog_not_a_crash(qtbot, window, tmp_path):
    (tmp_path / "run.json").write_text("{not json")
    window.files.open_path(tmp_path / "nope.wwi")
    assert "nope.wwi" in window._last_error.text()


def test_output_crs_choice_reaches_the_run_config(qtbot, window, sim_small, tmp_path):
    """Process > Output CRS: the choice is saved with the project and passed to the pipeline."""
    from waterway_gui.core.project import load_project

    window.project = Project(before=str(sim_small / "before"), after=str(sim_small / "after"),
                             run_dir=str(tmp_path / "run"))
    codes = [c for c, _ in window.crs_choices()]
    assert None in codes and 4490 in codes and 4547 in codes
    label = dict(window.crs_choices())[4547]
    assert "114" in label
    window.choose_crs(code=4490)
    assert window.run_config().crs_epsg == 4490
    path = window.project.save(tmp_path / "p.wwi")
    assert load_project(path).get("crs_epsg") == 4490
    window.choose_crs(code=None)
    assert window.run_config().crs_epsg is None


def test_zoomed_in_view_reads_the_visible_window_at_full_resolution(qtbot, window, run_dir):
    """Large DOMs open at overview resolution; zoomed in, the visible window is read from the
    GeoTIFFs at native resolution and shown over it; zoomed out, at screen resolution."""
    import rasterio
    from rasterio.windows import from_bounds

    from waterway_gui.gui.mapview import _rgba

    window.display_size = 256  # makes the small test DOM behave like a large one
    data = _open(qtbot, window, run_dir)
    assert data.after.pixel > 1.5 * data.gsd, "the base layer must be an overview"
    m = window.map
    assert not m.detail.isVisible()
    x0, y0, x1, y1 = data.after.bounds
    cx, cy, half = (x0 + x1) / 2, (y0 + y1) / 2, 50 * data.gsd
    m.zoom_to((cx - half, cy - half, cx + half, cy + half), pad=0)
    # Waited for by what it shows: a full-view read that the opening's timer started on a busy
    # machine may be the first detail to arrive, at screen resolution.
    qtbot.waitUntil(lambda: m.detail.isVisible() and m.detail_views is not None
                    and abs(m.detail_views[1].pixel - data.gsd) < 0.01 * data.gsd, timeout=10000)
    b, a, mag, mask = m.detail_views
    assert abs(a.pixel - data.gsd) < 0.01 * data.gsd, "the detail is read at native resolution"
    # The map shows the after DOM co-registered onto the before DOM (what the swipe compares).
    from waterway_gui.core.runfolder import RunFolder

    with rasterio.open(RunFolder(run_dir).display_dom("after")) as ds:
        assert ds.name.endswith("after_dom_coreg.tif")
        win = from_bounds(*a.bounds, transform=ds.transform).round_offsets().round_lengths()
        full = np.moveaxis(ds.read(window=win), 0, 2)
    assert full.shape == a.data.shape and np.array_equal(full, a.data)
    shown = m.detail.image[::-1]  # what the map draws (row 0 = north once flipped back)
    assert np.array_equal(shown[..., :3][a.valid], a.data[..., :3][a.valid])
    assert m.detail_overlay.isVisible() == (m.detail_d8 is not None)
    # Swipe mode recomposes the detail from the two epochs without reading again.
    window.change.set_mode("swipe")
    m.divider.setValue(cx)
    col = m.divider_column(b)
    shown = m.detail.image[::-1]
    assert np.array_equal(shown[:, :col, :3], _rgba(b)[:, :col, :3])
    assert np.array_equal(shown[:, col:, :3], _rgba(a)[:, col:, :3])
    # Zoomed out to the whole reach: read at screen resolution, never more pixels than the screen.
    # (In full parallel runs the view sometimes kept its previous range after one setRange: the
    # zoom is repeated until the view shows the reach, and the read is asked for that rectangle.)
    def zoomed_out():
        if m.vb.viewRect().width() < 0.99 * (x1 - x0):
            m.zoom_to(data.after.bounds, pad=0)
            return False
        return True

    m.zoom_to(data.after.bounds, pad=0)
    qtbot.waitUntil(zoomed_out, timeout=10000)
    qtbot.waitUntil(lambda: not m._detail_timer.isActive(), timeout=5000)
    m.request_detail(data.after.bounds)     # the newest request: its result is the one shown
    qtbot.waitUntil(lambda: m.detail_views is not None and m.detail_views[1].bounds[2] - m.detail_views[1].bounds[0]
                    > 0.9 * (x1 - x0), timeout=30000)
    _, a2, _, _ = m.detail_views
    assert a2.pixel > 1.5 * data.gsd, m.detail_error
    assert max(a2.data.shape[:2]) <= 1.2 * max(m.vb.width(), m.vb.height()) + 1


def test_a_task_started_when_the_previous_one_reports_is_not_refused(qtbot, window, monkeypatch):
    """The result of a worker reaches the GUI thread while the worker's thread is still ending;
    the task its callback starts (the load after a run) must run, not be refused as "already
    running" (it was, at random, and the run then showed nothing)."""
    import time

    from waterway_gui.gui.worker import Worker

    real_run = Worker.run

    def slow_end(self):
        real_run(self)
        time.sleep(0.5)   # the thread is still running when the result signal is handled

    monkeypatch.setattr(Worker, "run", slow_end)
    seen = []
    with qtbot.waitSignal(window.task_done, timeout=20000, check_params_cb=lambda n, ok: n == "second"):
        window.tasks.start("first", lambda progress: 1,
                     lambda _r: window.tasks.start("second", lambda progress: 2, seen.append))
    assert seen == [2]



def test_export_menu_items_deliver_in_a_worker_and_report_a_failure(qtbot, window, run_dir, tmp_path):
    """File → Export change polygons / PDF report run in the worker: the deliverables and the PDF
    are written and readable; an export into a path that cannot be a folder is an error dialog."""
    import rasterio

    _open(qtbot, window, run_dir)
    out = tmp_path / "delivered"
    with qtbot.waitSignal(window.task_done, timeout=120000, check_params_cb=lambda n, ok: n == "export") as sig:
        window.exports.export_changes_to(out)
    assert sig.args[1] is True
    tifs = sorted(out.glob("*.tif"))
    assert (out / "changes_reviewed.geojson").exists() and tifs
    for p in tifs:
        with rasterio.open(p) as ds:
            assert ds.width > 0 and ds.crs is not None
    pdf = tmp_path / "report.pdf"
    with qtbot.waitSignal(window.task_done, timeout=120000, check_params_cb=lambda n, ok: n == "report") as sig:
        window.exports.export_report_to(pdf)
    assert sig.args[1] is True and pdf.read_bytes()[:5] == b"%PDF-"
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    errors = window.errors_shown
    with qtbot.waitSignal(window.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "export") as sig:
        window.exports.export_changes_to(blocker)
    assert sig.args[1] is False and window.errors_shown == errors + 1


def test_processing_cluster_setting_reaches_the_runs(window, sim_small, tmp_path):
    window.project = Project(before=str(sim_small / "before"), after=str(sim_small / "after"),
                             run_dir=str(tmp_path / "run"))
    assert window.run_config().scheduler is None   # this computer's cores by default
    window.choose_scheduler(address=" tcp://10.0.0.5:8786 ")
    cfg = window.run_config()
    assert cfg.scheduler == "tcp://10.0.0.5:8786" and cfg.compute.scheduler == cfg.scheduler
    assert window.settings.value("scheduler") == "tcp://10.0.0.5:8786"
    window.choose_scheduler(address="")
    assert window.run_config().scheduler is None
