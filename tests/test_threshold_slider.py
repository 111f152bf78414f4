"""The threshold slider in the window: while it is dragged, the changed area, the region count,
the legend and the region table are the exact figures of the value shown (never of another, never
approximate); the release writes the same figures, on one job thread for the application's life."""

import shutil

import pytest

from waterway_gui.core.change.detect import load_index
from waterway_gui.core.runfolder import RunFolder


@pytest.fixture
def work(pair_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(pair_run, out)
    return out


def _open(qtbot, window, path):
    with qtbot.waitSignal(window.run_loaded, timeout=60000):
        assert window.files.open_path(path)


def _settled(qtbot, window):
    c = window.thresholds

    def done():
        assert c.figures_worker is not None and not c.figures_worker.isRunning() and c._figures_pending is None
    qtbot.waitUntil(done, timeout=30000)
    qtbot.wait(50)


def test_dragging_shows_the_exact_figures_of_the_value_shown(qtbot, window, work):
    _open(qtbot, window, work)
    pane = window.change
    index = load_index(RunFolder(work))
    assert index is not None
    thr = RunFolder(work).figures()["threshold"]
    pane.slider.setSliderDown(True)
    values = [v for v in (thr + 4.0, thr - 1.0, thr + 0.3, thr + 9.0) if index.covers(v)]
    assert len(values) >= 3
    for t in values:
        for v in (t - 0.5, t - 0.2, t):           # several moves in a row: the last one's figures
            pane.slider.setValue(int(round(v * 10)))
        _settled(qtbot, window)
        t = pane.value()
        fig, _ = index.figures(t)
        cover = fig.common_area_m2
        assert pane.area.text() == pane.tr("{0:,.1f} m² ({1:.2f} % of the common coverage)").format(
            fig.changed_area_m2, 100 * fig.changed_area_m2 / cover)
        assert pane.count.text() == str(len(fig.regions)) and "≈" not in pane.count.text()
        assert pane.table.rowCount() == len(fig.regions)
        for row, r in enumerate(fig.regions):
            assert pane.table.item(row, 0).text() == str(r.id)
            assert pane.table.item(row, 1).text() == f"{r.area_m2:.1f}"
        assert f"{fig.class_bounds[0]:.1f} – {fig.class_bounds[1]:.1f}" in pane.legend.text()
    with qtbot.waitSignal(window.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
        pane.slider.setSliderDown(False)
        pane.slider.sliderReleased.emit()
    run = RunFolder(work).figures()
    assert run["threshold"] == pytest.approx(t, abs=1e-9)
    assert run["regions"] == len(fig.regions)
    assert run["changed_area_m2"] == pytest.approx(fig.changed_area_m2, rel=1e-12)
    assert len(RunFolder(work).region_rows()) == len(fig.regions)
    jobs = window.thresholds.jobs
    assert jobs is not None
    with qtbot.waitSignal(window.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
        pane.spin.setValue(values[0])
        pane.spin.editingFinished.emit()
    assert window.thresholds.jobs is jobs and jobs._thread.is_alive()
    assert RunFolder(work).figures()["threshold"] == pytest.approx(values[0], abs=0.05)


def test_below_the_index_floor_the_figures_wait_for_the_release(qtbot, window, work):
    _open(qtbot, window, work)
    pane = window.change
    index = load_index(RunFolder(work))
    index.meta["floor"] = RunFolder(work).figures()["threshold"] + 5.0
    index.save(RunFolder(work).change_levels)
    pane.slider.setSliderDown(True)
    pane.slider.setValue(int(round((index.floor - 2.0) * 10)))
    _settled(qtbot, window)
    assert "on release" in pane.area.text() and pane.count.text() == "…"
    t = pane.value()
    with qtbot.waitSignal(window.task_done, timeout=60000, check_params_cb=lambda n, ok: n == "threshold"):
        pane.slider.setSliderDown(False)
        pane.slider.sliderReleased.emit()
    assert "on release" not in pane.area.text()
    assert RunFolder(work).figures()["threshold"] == pytest.approx(t, abs=1e-9)
    assert load_index(RunFolder(work)).covers(t)
