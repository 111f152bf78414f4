"""The threshold index (change/levels.py): its figures, region list and rasters at a threshold
equal a full re-detection at that threshold, over a sweep of thresholds, with hysteresis and the
morphological clean-up, across row blocks."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from waterway_gui.core.actions import detect, rethreshold
from waterway_gui.core.change import ChangeOptions
from waterway_gui.core.change import regions as rg
from waterway_gui.core.change.detect import apply_threshold, load_index
from waterway_gui.core.runfolder import RunFolder

H, W, GSD = 384, 320, 0.1
# Under bench/mutation.py (mutmut's copy runs from mutants/) the fixtures are made for each test:
# mutmut runs for a mutant only the tests that called the mutated function, and a module-wide
# fixture's calls count for the first test that used it only.
SCOPE = "function" if Path(__file__).resolve().parents[1].name == "mutants" else "module"
OPTS = dict(method="difference", auto_water=False, coregister=False, min_area_m2=1.0, morph_radius_px=2,
            close_radius_px=3, merge_m=0.2, hysteresis=0.6)


def _write(path, arr):
    with rasterio.open(path, "w", driver="GTiff", width=W, height=H, count=3, dtype="uint8", crs="EPSG:32649",
                       transform=from_origin(500000, 3300000, GSD, GSD)) as ds:
        ds.write(arr)


@pytest.fixture(scope=SCOPE)
def pair(tmp_path_factory):
    """A textured pair with changes of several strengths (some across the 128-row blocks, one
    joined to another only through a weak bridge the hysteresis grows into, small ones the
    opening removes) and a nodata corner."""
    folder = tmp_path_factory.mktemp("levels")
    rng = np.random.default_rng(5)
    base = np.stack([cv2.GaussianBlur(b, (0, 0), 2) for b in rng.normal(120, 25, (3, H, W))])
    after = base + rng.normal(0, 4, base.shape)
    for (r0, r1, c0, c1), dv in [((100, 160, 40, 120), 70), ((120, 140, 120, 200), 18), ((110, 170, 200, 260), 45),
                                 ((240, 300, 30, 90), 30), ((250, 262, 150, 300), 24), ((320, 340, 200, 230), 55),
                                 ((20, 24, 20, 24), 90), ((60, 75, 250, 265), 38), ((200, 260, 180, 186), 60)]:
        after[:, r0:r1, c0:c1] += dv * np.array([1.0, -0.6, 0.4])[:, None, None]
    before = np.clip(base, 0, 255).astype(np.uint8)
    after = np.clip(after, 0, 255).astype(np.uint8)
    before[:, 340:, 280:] = 0
    _write(folder / "b.tif", before)
    _write(folder / "a.tif", after)
    return folder


def _region_rows(res):
    return [(r.id, r.area_m2, r.perimeter_m, r.centroid_e, r.centroid_n, r.lat, r.lon, r.mean_d, r.max_d, r.bbox,
             r.significance, json.dumps(r.geometry, sort_keys=True)) for r in res.regions]


def _read(path):
    with rasterio.open(path) as ds:
        return ds.read(1)


@pytest.fixture(scope=SCOPE)
def run(pair, tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(rg, "STRIP_PIXELS", 128 * W)
    out = tmp_path_factory.mktemp("run") / "run"
    detect(pair / "b.tif", pair / "a.tif", out, ChangeOptions(threshold=12.0, **OPTS))
    yield out
    mp.undo()


def test_cleaning_in_grey_levels_is_the_binary_clean_up_at_every_level():
    rng = np.random.default_rng(0)
    for _ in range(100):
        h, w = rng.integers(3, 50, 2)
        d = rng.gamma(2.0, 4.0, (h, w)).astype(np.float32)
        valid = rng.random((h, w)) > 0.1
        ro, rm = rng.integers(0, 5, 2)
        ko = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * ro + 1,) * 2) if ro else None
        km = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rm + 1,) * 2) if rm else None
        f = rg.cleaned(d, valid, ko, km)
        for low in rng.uniform(0, 20, 4):
            m = ((d > low) & valid).astype(np.uint8)
            if ko is not None:
                m = cv2.morphologyEx(m, cv2.MORPH_OPEN, ko)
            if km is not None:
                m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, km)
            assert np.array_equal((m > 0) & valid, (f > low) & valid)


def test_the_pieces_carry_the_cleaned_magnitude_of_the_whole_rows():
    """F computed on each piece's box with its margin equals F of the whole rows (halo
    included) there, for several radii, pieces at the rows' edges and at the halo's."""
    from types import SimpleNamespace

    rng = np.random.default_rng(4)
    for ro, rm in ((0, 0), (1, 0), (2, 3), (4, 8), (0, 5)):
        d = cv2.GaussianBlur(rng.gamma(2.0, 6.0, (140, 170)).astype(np.float32), (0, 0), 1.5)
        yy, xx = np.mgrid[:140, :170]
        for cy, cx, r in rng.uniform((0, 0, 3), (140, 170, 14), (14, 3)):
            d[(yy - cy) ** 2 + (xx - cx) ** 2 < r * r] += 40.0
        valid = rng.random(d.shape) > 0.02
        ko = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * ro + 1,) * 2) if ro else None
        km = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rm + 1,) * 2) if rm else None
        s = slice(12, 128)
        ctx = rg.RegionContext("", "", 170, 140, (0.1, 0, 0, 0, -0.1, 0), open_r=ro, merge_r=rm, floor=1.0,
                               floor_low=float(np.quantile(d, 0.75)), min_px=5)
        bp = rg.block_pieces(ctx, SimpleNamespace(open_k=ko, close_k=km), d, valid, s)
        whole = rg.cleaned(d, valid, ko, km)[s]
        assert len(bp.area) > 3
        at = 0
        for top, left, h, w in bp.box:
            f = bp.f[at:at + h * w].reshape(h, w)
            inside = f > -1
            assert inside.any() and np.array_equal(f[inside], whole[top:top + h, left:left + w][inside])
            assert np.array_equal(bp.d[at:at + h * w].reshape(h, w), d[s][top:top + h, left:left + w])
            at += h * w


@pytest.mark.parametrize("t", [12.0, 13.3, 16.0, 21.7, 28.0, 40.5])
def test_index_figures_equal_a_full_detection_at_that_threshold(run, pair, tmp_path, monkeypatch, t):
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    index = load_index(RunFolder(run))
    assert index is not None and len(index.blocks) == 3 and index.covers(t)
    fig, _ = index.figures(t)
    full = detect(pair / "b.tif", pair / "a.tif", tmp_path / "full", ChangeOptions(threshold=t, **OPTS))
    assert fig.changed_area_m2 == full.changed_area_m2
    assert fig.common_area_m2 == full.common_area_m2
    assert fig.class_bounds == full.class_bounds and fig.grow_threshold == full.grow_threshold
    assert len(fig.regions) == len(full.regions)
    assert _region_rows(type(full)(**{**full.__dict__, "regions": fig.regions})) == _region_rows(full)


def test_the_sweep_finds_different_regions_and_the_release_writes_the_full_outputs(run, pair, tmp_path, monkeypatch):
    """Over a sweep of the slider's values the index's figures change (regions appear, merge
    and vanish) and each equals the row block passes over D at that threshold; the release
    written from the index is, file for file, the full re-detection's."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    index = load_index(RunFolder(run))
    counts = set()
    slow = tmp_path / "slow"
    slow.mkdir()
    for name in ("change_magnitude.tif", "change_mask.tif"):
        (slow / name).write_bytes((run / name).read_bytes())
    for t in np.arange(index.floor if index.floor > 9.0 else 9.0, 60.0, 2.35):
        t = float(round(t, 1))
        fig, _ = index.figures(t)
        (slow / "change_levels.npz").unlink(missing_ok=True)
        full = apply_threshold(slow, t, ChangeOptions(**OPTS))
        counts.add(len(fig.regions))
        assert fig.changed_area_m2 == full.changed_area_m2, t
        assert _region_rows(type(full)(**{**full.__dict__, "regions": fig.regions})) == _region_rows(full), t
    assert len(counts) >= 3
    t = 21.7
    fast = rethreshold(run, t, ChangeOptions(**OPTS))
    full = detect(pair / "b.tif", pair / "a.tif", tmp_path / "full", ChangeOptions(threshold=t, **OPTS))
    assert fast.changed_area_m2 == full.changed_area_m2
    for name in ("change_mask.tif", "change_color.tif"):
        assert np.array_equal(_read(run / name), _read(tmp_path / "full" / name)), name
    for name in ("changes.csv", "change_legend.json"):
        assert (run / name).read_text() == (tmp_path / "full" / name).read_text(), name
    doc = json.loads((run / "changes.geojson").read_text())
    want = json.loads((tmp_path / "full" / "changes.geojson").read_text())
    assert doc == want


def test_below_the_floor_the_release_passes_over_d_and_lowers_the_floor(run, monkeypatch):
    """An index of a few pixels (a high floor) answers only the thresholds above its floor; a
    release below it passes over D, with the same result, and leaves an index from a floor at or
    below the new threshold."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    monkeypatch.setattr("waterway_gui.core.change.levels.INDEX_PX", 2000)
    RunFolder(run).change_levels.unlink()
    apply_threshold(run, 30.0, ChangeOptions(**OPTS))
    high = load_index(RunFolder(run))
    assert 12.0 < high.floor <= 30.0 and high.covers(30.0) and not high.covers(12.0)
    assert high.meta["pixels"] < RunFolder(run).change_levels.stat().st_size
    with pytest.raises(ValueError):
        high.figures(12.0)
    monkeypatch.setattr("waterway_gui.core.change.levels.INDEX_PX", 8_000_000)
    low = apply_threshold(run, 12.0, ChangeOptions(**OPTS), index=high)
    again = load_index(RunFolder(run))
    assert again.covers(12.0)
    assert again.figures(12.0)[0].changed_area_m2 == low.changed_area_m2
    assert again.figures(30.0)[0].regions == high.figures(30.0)[0].regions


def _pid(_context, _item):
    import os

    return os.getpid()


def test_one_worker_pool_serves_every_job_of_the_job_thread():
    """Jobs on the job thread run their tasks on the same worker processes (started once), not
    on a pool per job; close ends them."""
    import os

    from waterway_gui.core.change.session import JobThread
    from waterway_gui.core.compute import Compute, run_tasks

    compute = Compute(workers=2)
    jobs = JobThread(compute)
    try:
        first = jobs.run(lambda: set(run_tasks(compute, _pid, None, range(8))))
        second = jobs.run(lambda: set(run_tasks(compute, _pid, None, range(8))))
        assert first and os.getpid() not in first and second <= first
        with pytest.raises(ZeroDivisionError):
            jobs.run(lambda: 1 / 0)
        assert jobs.run(lambda: set(run_tasks(compute, _pid, None, range(8)))) <= first
    finally:
        jobs.close()
    assert not jobs._thread.is_alive()


def test_slider_index_follows_the_run_folder(run, monkeypatch):
    """The slider's index is the run folder's, read again when its file changes; None where the
    folder has none or it does not answer the threshold."""
    from waterway_gui.core.change.session import SliderIndex

    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    monkeypatch.setattr("waterway_gui.core.change.session.run_options", lambda names: ChangeOptions(**OPTS))
    slider = SliderIndex(run)
    index = slider.index()
    assert index is not None and slider.index() is index
    fig = slider.figures(25.0)
    assert fig.regions == [] and fig.count == len(index.figures(25.0)[0].regions)
    monkeypatch.setattr("waterway_gui.core.change.session.run_options", lambda names: ChangeOptions())
    RunFolder(run).change_levels.touch()
    assert slider.index() is None and slider.figures(25.0) is None


@pytest.mark.parametrize("rule", [dict(hysteresis=1.0, morph_radius_px=0, close_radius_px=0, merge_m=0.0),
                                  dict(hysteresis=0.3, morph_radius_px=3, close_radius_px=1, merge_m=0.0,
                                       min_area_m2=0.3)])
def test_other_rules_of_the_regions(run, tmp_path, monkeypatch, rule):
    """Without hysteresis or clean-up, and with a strong hysteresis and a large opening: the
    index built by a re-threshold answers a sweep as the passes over D do."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    opts = ChangeOptions(**{**OPTS, **rule})
    folder = tmp_path / "other"
    folder.mkdir()
    for name in ("change_magnitude.tif", "change_mask.tif"):
        (folder / name).write_bytes((run / name).read_bytes())
    apply_threshold(folder, 15.0, opts)
    index = load_index(RunFolder(folder))
    assert index.holds_for(opts, GSD) and not index.holds_for(ChangeOptions(**OPTS), GSD)
    for t in (index.floor + 0.05, 17.5, 26.3, 44.0):
        fig, _ = index.figures(t)
        RunFolder(folder).change_levels.unlink()
        full = apply_threshold(folder, t, opts)
        assert fig.changed_area_m2 == full.changed_area_m2 and fig.class_bounds == full.class_bounds, t
        assert _region_rows(type(full)(**{**full.__dict__, "regions": fig.regions})) == _region_rows(full), t


# --- A raised index (ThresholdIndex.raised and build's raising) ---------------------------------

def _full_at(run, folder: Path, t: float, opts=None):
    """A full re-threshold at ``t`` (the row block passes over D, no index) in a copy of the
    run's D: its result and its change mask."""
    folder.mkdir(exist_ok=True)
    for name in ("change_magnitude.tif", "change_mask.tif"):
        (folder / name).write_bytes((run / name).read_bytes())
    RunFolder(folder).change_levels.unlink(missing_ok=True)
    res = apply_threshold(folder, t, ChangeOptions(**(opts or OPTS)))
    return res, _read(folder / "change_mask.tif")


def _rasters(index):
    """F and D of an index's pieces on the whole raster (F -1 outside its pieces' regions, D nan
    outside their boxes) and each piece's box; the pieces' layout checked on the way."""
    f = np.full((H, W), -1.0, np.float32)
    d = np.full((H, W), np.nan, np.float32)
    sizes = index.pieces[:, 3] * index.pieces[:, 4]
    assert np.array_equal(index.pieces[:, 5], np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64))
    assert index.meta["pixels"] == int(sizes.sum()) == len(index.f) == len(index.d)
    boxes = []
    for b, r, c, h, w, off in index.pieces:
        r0, r1 = index.blocks[b]
        assert r0 <= r and r + h <= r1 and 0 <= c and c + w <= W and h > 0 and w > 0
        box = (slice(r, r + h), slice(c, c + w))
        f[box] = np.maximum(f[box], index.f[off:off + h * w].reshape(h, w))
        d[box] = index.d[off:off + h * w].reshape(h, w)
        boxes.append((int(b), int(r), int(c), int(h), int(w), index.f[off:off + h * w].tobytes(),
                      index.d[off:off + h * w].tobytes()))
    return f, d, sorted(boxes)


def _block_mask(index, lv):
    """The change mask the index's rasters would be written with at ``lv``'s threshold."""
    outs = list(index.block_outputs(lv, index._bounds(lv)))
    assert [o.rows for o in outs] == [tuple(map(int, b)) for b in index.blocks]
    for o in outs:
        assert o.changed == int((o.mask == 1).sum()) and (o.classes is None) == (o.changed == 0)
        if o.classes is not None:
            assert ((o.classes > 0) == (o.mask == 1)).all()
    return np.concatenate([o.mask for o in outs])


def _same_figures(a, b):
    assert (a.changed_area_m2, a.common_area_m2, a.grow_threshold, a.class_bounds, a.count) == \
        (b.changed_area_m2, b.common_area_m2, b.grow_threshold, b.class_bounds, b.count)
    assert [(r.area_m2, r.mean_d, r.max_d, r.bbox, r.significance, r.geometry) for r in a.regions] == \
        [(r.area_m2, r.mean_d, r.max_d, r.bbox, r.significance, r.geometry) for r in b.regions]


@pytest.mark.parametrize("floor", [13.3, 22.5, 47.0])
def test_a_raised_index_holds_the_regions_at_its_floor_and_answers_above_it(run, tmp_path, monkeypatch, floor):
    """Raised to a floor, the index holds exactly the pixels of the regions a full re-threshold
    at that floor finds (F there as the index had it, D on their whole boxes), in tight boxes
    within the row blocks; from there it answers every threshold at or above the floor as the
    full passes over D do (figures, regions, mask), and below it none."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    index = load_index(RunFolder(run))
    assert index.floor < 13.0
    high = index.raised(floor)
    assert high.floor == floor and high.covers(floor) and not high.covers(np.nextafter(floor, 0))
    assert high.meta["pixels"] < index.meta["pixels"] and len(high.pieces) > 0
    assert {k: v for k, v in high.meta.items() if k not in ("floor", "pixels")} == \
        {k: v for k, v in index.meta.items() if k not in ("floor", "pixels")}
    assert high.hist is index.hist and high.bits is index.bits and high.blocks is index.blocks
    full, mask = _full_at(run, tmp_path / "full", floor)
    f, d, _ = _rasters(high)
    f0, d0, _ = _rasters(index)
    inside = f > -1
    assert np.array_equal(inside, mask == 1)
    assert np.array_equal(f[inside], f0[inside]) and (f[inside] > floor * OPTS["hysteresis"]).all()
    boxed = ~np.isnan(d)
    assert np.array_equal(d[boxed], d0[boxed])
    for _, r, c, h, w, _ in high.pieces:         # each box the tight box of what it holds
        held = inside[r:r + h, c:c + w]
        assert held[0].any() and held[-1].any() and held[:, 0].any() and held[:, -1].any()
    fig, lvl = high.figures(floor)
    assert fig.changed_area_m2 == full.changed_area_m2 and fig.class_bounds == full.class_bounds
    assert _region_rows(type(full)(**{**full.__dict__, "regions": fig.regions})) == _region_rows(full)
    assert np.array_equal(_block_mask(high, lvl), mask)
    for t in (floor + 0.4, floor + 6.1, 2 * floor + 3.0):
        a, la = high.figures(t)
        b, lb = index.figures(t)
        _same_figures(a, b)
        assert np.array_equal(_block_mask(high, la), _block_mask(index, lb)), t
    with pytest.raises(ValueError):
        high.figures(floor - 0.5)


def test_raising_in_steps_is_raising_at_once(run, monkeypatch):
    """The index raised to a floor is the same whether raised once or through a lower floor
    (build raises it in steps), and raising to its own floor changes nothing."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    index = load_index(RunFolder(run))
    once = index.raised(30.0)
    steps = index.raised(14.0).raised(22.0).raised(30.0)
    assert _rasters(once)[2] == _rasters(steps)[2]
    assert _rasters(once.raised(30.0))[2] == _rasters(once)[2]
    _same_figures(once.figures(31.0)[0], steps.figures(31.0)[0])


def test_an_index_raised_above_every_change_answers_no_change(run, tmp_path, monkeypatch):
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    index = load_index(RunFolder(run))
    top = float(index.d.max()) + 1.0
    high = index.raised(top)
    assert high.pieces.shape == (0, 6) and len(high.f) == len(high.d) == 0 == high.meta["pixels"]
    assert high.pieces.dtype == np.int64 and high.f.dtype == high.d.dtype == np.float32   # the file's layout
    fig, lvl = high.figures(top)
    full, mask = _full_at(run, tmp_path / "full", top)
    assert fig.count == 0 == len(full.regions) and fig.regions == [] and fig.changed_area_m2 == 0.0
    assert fig.common_area_m2 == full.common_area_m2 > 0
    assert np.array_equal(_block_mask(high, lvl), mask) and (mask != 1).all() and (mask == 0).any()


def test_the_index_is_raised_until_its_pieces_fit(run, tmp_path, monkeypatch):
    """When the pieces' boxes at the histogram's floor exceed INDEX_PX, the index is raised in
    steps to the lowest of them whose pieces fit: the index saved is the one raised at once to
    its floor from an index of every level, holds at most INDEX_PX pixels where a lower step's
    would not, and answers the run's threshold and above as the full passes do."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    monkeypatch.setattr("waterway_gui.core.change.levels.INDEX_PX", 20_000)
    from waterway_gui.core.change import levels

    t, hy = 30.0, OPTS["hysteresis"]
    index = load_index(RunFolder(run))
    full, mask = _full_at(run, tmp_path / "full", t)
    built = load_index(RunFolder(tmp_path / "full"))
    steps = [levels.choose_floor(built.hist, t, hy, 20_000 * 0.85 ** k) for k in range(21)]
    assert steps[0] < built.floor < t                # raised, and not to the threshold
    assert index.raised(steps[0]).meta["pixels"] > 20_000
    assert built.meta["pixels"] <= 20_000
    k = steps.index(built.floor)
    assert k > 1 and all(index.raised(s).meta["pixels"] > 20_000 for s in steps[:k] if s < built.floor)
    assert _rasters(built)[2] == _rasters(index.raised(built.floor))[2]
    for v in (t, 41.0):
        _same_figures(built.figures(v)[0], index.figures(v)[0])
    fig, lvl = built.figures(t)
    assert _region_rows(type(full)(**{**full.__dict__, "regions": fig.regions})) == _region_rows(full)
    assert np.array_equal(_block_mask(built, lvl), mask)


# --- The slider's speed-ups: one labelling on the canvas, shapes kept between moves ----------------

def test_moves_back_and_forth_equal_a_fresh_index_at_every_value(run):
    """Shapes kept from earlier moves (and the labelling kept from the figures asked just
    before the region list of the same value) give the regions a fresh index gives at each
    value of a walk that comes back to its values, warmed first at the run's threshold; the
    cache let go beyond its vertex budget changes nothing either."""
    from waterway_gui.core.change import levels

    walked = load_index(RunFolder(run))
    walked.warm(12.0)
    assert walked._shapes and walked._last is not None and walked._last.t == 12.0
    for t in (12.0, 13.3, 12.0, 21.7, 13.3, 40.5, 21.7, 12.0):
        fresh = load_index(RunFolder(run)).figures(t)[0]
        count = walked.figures(t, regions=False)[0]
        again = walked.figures(t)[0]
        assert count.regions == [] and count.count == len(again.regions) == fresh.count
        assert again.regions == fresh.regions and again.class_bounds == fresh.class_bounds, t
        assert again.changed_area_m2 == fresh.changed_area_m2
    held = sum(s.vertices for s in walked._shapes.values())
    assert held == walked._shape_vertices <= levels.SHAPE_CACHE_VERTICES
    small = load_index(RunFolder(run))
    small_budget = max(s.vertices for s in walked._shapes.values())
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(levels, "SHAPE_CACHE_VERTICES", small_budget)
        for t in (13.3, 21.7, 13.3):
            assert small.figures(t)[0].regions == load_index(RunFolder(run)).figures(t)[0].regions
        assert small._shape_vertices <= small_budget or len(small._shapes) == 1


def test_the_canvas_keeps_every_piece_apart_and_whole():
    """The pieces laid out on the canvas: each piece's box of F and D where it was put, no two
    boxes touching (a gap of -inf between them), and each box corner found back by piece_of."""
    from waterway_gui.core.change import canvas

    rng = np.random.default_rng(3)
    hw = rng.integers(1, 60, (80, 2))
    hw[0] = (3, 2500)                                   # wider than the canvas's own width
    sizes = hw[:, 0] * hw[:, 1]
    offs = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    pieces = np.column_stack([np.zeros(80, np.int64), np.zeros(80, np.int64), np.zeros(80, np.int64),
                              hw[:, 0], hw[:, 1], offs]).astype(np.int64)
    f = rng.uniform(0, 50, int(sizes.sum())).astype(np.float32)
    d = rng.uniform(0, 50, int(sizes.sum())).astype(np.float32)
    cv = canvas.layout(pieces, np.array([[0, 100]]), f, d)
    owner = np.full(cv.f.shape, -1)
    for p, ((y, x), (h, w, off)) in enumerate(zip(cv.origin, pieces[:, 3:6])):
        box = (slice(y, y + h), slice(x, x + w))
        assert np.array_equal(cv.f[box].ravel(), f[off:off + h * w]) and np.array_equal(cv.d[box].ravel(), d[off:off + h * w])
        grown = (slice(max(y - 1, 0), y + h + 1), slice(max(x - 1, 0), x + w + 1))
        assert (owner[grown] == -1).all()
        owner[box] = p
        assert cv.piece_of(np.array([y, y + h - 1]), np.array([x, x + w - 1])).tolist() == [p, p]
    assert np.isneginf(cv.f[owner == -1]).all()
    assert np.array_equal(cv.bins[owner >= 0], rg.bin_of(cv.d[owner >= 0]))


def test_the_canvas_lists_each_pieces_pixels_on_its_blocks_borders():
    """Pieces of a row block (rows 0-10) that reach its top or bottom border: the canvas lists,
    by block, the canvas index and raster column of each of their pixels in that first or last
    row (those of the piece: F above -1, not the box's -1 around it), for the join across borders; a
    piece of one row at the bottom border is listed from that row."""
    from waterway_gui.core.change import canvas

    rng = np.random.default_rng(5)
    # block, first row, first column, height, width: across the block, bottom only, one row at the bottom
    boxes = [(0, 0, 5, 10, 4), (0, 7, 20, 3, 3), (0, 9, 30, 1, 2), (0, 3, 40, 4, 5)]
    sizes = [h * w for *_, h, w in boxes]
    offs = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    pieces = np.array([(*bx, off) for bx, off in zip(boxes, offs)], np.int64)
    f = rng.uniform(0, 50, sum(sizes)).astype(np.float32)
    f[rng.random(len(f)) < 0.3] = -1.0                          # the box's pixels outside its piece
    cv = canvas.layout(pieces, np.array([[0, 10]]), f, f)
    width = cv.f.shape[1]
    want = {"tops": set(), "bottoms": set()}
    for (y0, x0), (_, r, c, h, w, off) in zip(cv.origin, pieces):
        rows = f[off:off + h * w].reshape(h, w)
        for side, row, at in (("tops", 0, r == 0), ("bottoms", h - 1, r + h == 10)):
            if at:
                want[side] |= {((y0 + row) * width + x0 + k, c + k) for k in np.flatnonzero(rows[row] > -1)}
    for side, got in (("tops", cv.tops), ("bottoms", cv.bottoms)):
        idx, cols = got[0]
        assert set(zip(idx.tolist(), cols.tolist())) == want[side] and len(idx) == len(want[side]), side


def test_region_geojson_is_shapelys_mapping():
    """The region list's geometry written without shapely's per-coordinate loop: the same
    tuples as ``mapping`` for a polygon with holes and a multipolygon."""
    from shapely.geometry import MultiPolygon, Polygon, mapping

    from waterway_gui.core.change.shapes import geojson

    holed = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)], [[(2, 2), (3, 2), (3, 3)], [(5, 5), (6, 5), (6, 7)]])
    multi = MultiPolygon([holed, Polygon([(20, 0), (21.5, 0), (21, 1e-7)])])
    for g in (holed, multi, holed.normalize(), multi.normalize()):
        assert geojson(g) == mapping(g) and type(geojson(g)["coordinates"]) is type(mapping(g)["coordinates"])


def test_a_raised_index_is_the_one_the_labelling_pass_builds_from_that_floor(run, tmp_path, monkeypatch):
    """The pieces, F and D of an index raised to a floor are, byte for byte and in the same
    layout (int64 pieces, float32 F and D, -1 outside a piece's region), those the labelling
    pass keeps when its floor is that one."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    index = load_index(RunFolder(run))
    for floor in (17.0, 22.5):
        monkeypatch.setattr("waterway_gui.core.change.levels.choose_floor", lambda *a, f=floor, **k: f)
        _full_at(run, tmp_path / f"at{floor}", 30.0)
        direct = load_index(RunFolder(tmp_path / f"at{floor}"))
        high = index.raised(floor)
        assert direct.floor == high.floor == floor
        assert _rasters(direct)[2] == _rasters(high)[2]
        for a in (direct, high):
            assert a.pieces.dtype == np.int64 and a.f.dtype == a.d.dtype == np.float32
            assert set(np.unique(a.f[a.f <= floor * OPTS["hysteresis"]]).tolist()) == {-1.0}


def _flat_pair(folder: Path, h: int, w: int, patches):
    """A flat pair (no texture: D is the same over a patch) with ``patches`` of change, each
    (rows, columns, DN)."""
    before = np.full((3, h, w), 100, np.uint8)
    after = before.copy()
    for (r0, r1), (c0, c1), dv in patches:
        after[:, r0:r1, c0:c1] += np.uint8(dv)
    for name, arr in (("b.tif", before), ("a.tif", after)):
        with rasterio.open(folder / name, "w", driver="GTiff", width=w, height=h, count=3, dtype="uint8",
                           crs="EPSG:32649", transform=from_origin(500000, 3300000, GSD, GSD)) as ds:
            ds.write(arr)


@pytest.mark.parametrize("canvas_w", [2048, 40])
def test_equal_regions_nested_boxes_and_a_width_of_odd_bytes(tmp_path, monkeypatch, canvas_w):
    """Regions of equal significance are listed in raster order, as the full passes list them;
    a region inside another's box, and a piece that drops out before the block's others, leave
    the mask as the full passes write it; a raster whose rows are not whole bytes of the
    analysed-pixel bits is read back right (163 columns); the pieces on one shelf of the canvas
    or on many (40 columns wide) give the same."""
    monkeypatch.setattr("waterway_gui.core.change.canvas.CANVAS_W", canvas_w)
    h, w = 300, 163                       # row blocks 0-128, 128-256, 256-300
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * w)
    monkeypatch.setattr("waterway_gui.core.change.levels.choose_floor", lambda *a, **k: 10.0)
    patches = [((2, 6), (40, 52), 16)]    # a weak patch, first in its block
    patches += [(r, c, 40) for r, c in [((10, 16), (20, 26)), ((10, 16), (120, 126))]]
    patches += [((56, 62), (40, 86), 25), ((40, 62), (80, 86), 25),      # an L whose box holds ...
                ((40, 46), (50, 56), 60),                                # ... a square before it
                ((120, 136), (110, 150), 50), ((262, 290), (30, 150), 30)]
    # Four equal squares on one weak patch: one piece at the floor, four equal regions above it.
    patches += [((140, 200), (5, 95), 16)] + [((r, r + 6), (c, c + 6), 24) for r in (155, 180) for c in (25, 65)]
    _flat_pair(tmp_path, h, w, patches)
    opts = dict(OPTS, hysteresis=1.0, morph_radius_px=0, close_radius_px=0, merge_m=0.0, min_area_m2=0.2)
    detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "run", ChangeOptions(threshold=12.0, **opts))
    index = load_index(RunFolder(tmp_path / "run"))
    assert index.floor == 10.0 and len(index.blocks) == 3
    for t in (12.0, 20.0, 30.0):
        folder = tmp_path / f"full{t}"
        folder.mkdir()
        full = detect(tmp_path / "b.tif", tmp_path / "a.tif", folder, ChangeOptions(threshold=t, **opts))
        fig, lvl = index.figures(t)
        equal = len({r.significance for r in full.regions}) < len(full.regions)
        assert _region_rows(type(full)(**{**full.__dict__, "regions": fig.regions})) == _region_rows(full), t
        masks = list(index.block_outputs(lvl, fig.class_bounds))
        assert np.array_equal(np.concatenate([o.mask for o in masks]), _read(folder / "change_mask.tif")), t
        classes = [o.classes if o.classes is not None else np.zeros_like(o.mask) for o in masks]
        assert np.array_equal(np.concatenate(classes), _read(folder / "change_color.tif")), t
        assert equal or t == 30.0                       # equal ones there (the squares, two by two)
        fmax = [float(index.f[off:off + ph * pw].max()) for _, _, _, ph, pw, off in index.pieces]
        first = min(range(len(fmax)), key=lambda p: tuple(index.pieces[p, :3]))
        assert (fmax[first] <= t) == (t > 12.0)         # the weak one gone, before the block's others


@pytest.mark.parametrize("slack", [-10**9, 0, 10**9])
def test_grouped_traces_are_the_traces_one_by_one(run, monkeypatch, slack):
    """Regions traced one by one on their boxes, in groups, or all in one window of the canvas
    are the same polygons to the bit."""
    from waterway_gui.core.change import levels

    want = {t: load_index(RunFolder(run)).figures(t)[0].regions for t in (12.0, 21.7, 40.5)}
    monkeypatch.setattr(levels, "GROUP_SLACK_PX", slack)
    for t, regions in want.items():
        index = load_index(RunFolder(run))
        lv = index._label(t)
        index._boxes(lv)
        groups = levels._groups(lv.box, [int(s) for s in np.flatnonzero(lv.kept)])
        assert (len(groups) == int(lv.kept.sum())) if slack < 0 else (len(groups) == 1) if slack > 0 else True
        assert index.figures(t)[0].regions == regions, t


def test_a_pixel_exactly_on_a_class_bound_is_in_the_class_above(tmp_path):
    """Class k holds b[k-1] <= D < b[k]: the flat patches' D (16, 24 and 40 DN exactly) on the
    bounds 16 and 24 are coloured in the class that starts there, the one between bounds in its
    own."""
    h, w = 60, 80
    _flat_pair(tmp_path, h, w, [((5, 15), (5, 20), 16), ((20, 30), (5, 20), 24), ((40, 50), (30, 60), 40)])
    opts = dict(OPTS, hysteresis=1.0, morph_radius_px=0, close_radius_px=0, merge_m=0.0, min_area_m2=0.2)
    detect(tmp_path / "b.tif", tmp_path / "a.tif", tmp_path / "run", ChangeOptions(threshold=12.0, **opts))
    index = load_index(RunFolder(tmp_path / "run"))
    _, lvl = index.figures(12.0)
    d = _rasters(index)[1][:h, :w]                   # D of the pieces (nan elsewhere)
    bounds = [12.0, 16.0, 24.0, 32.0, 48.0]
    outs = list(index.block_outputs(lvl, bounds))
    classes = np.concatenate([o.classes if o.classes is not None else np.zeros_like(o.mask) for o in outs])
    on = classes > 0
    assert (d[on] == 16.0).sum() >= 20 and (d[on] == 24.0).sum() >= 20 and ((d[on] > 15.9) & (d[on] < 16.0)).any()
    for k in range(1, len(bounds)):
        inside = (d >= bounds[k - 1]) & ((d < bounds[k]) | (k == len(bounds) - 1)) & on
        assert inside.any() and (classes[inside] == k).all(), k


# Mutants of change/canvas.py these tests leave alive (bench/mutation.py, 24 Dec on 501b9a7: 195 of
# 195 tried, 24 survived, 20 left; change/shapes.py: 47 of 197 tried, none survived, 150 untried), and why:
# - Equivalent (the canvas laid out otherwise, its pieces still apart and found: only its size
#   changes): the pieces' order (`+` for `-` in either lexsort key, the width for the height), a
#   gap of 2 between pieces or shelves, a first row, column or shelf height of 1, a new shelf a
#   pixel early (`>=`), a wider canvas by one column, a height of at least 2; np.full's dtype
#   dropped or None (GAP is float32), the shelves' int64 dropped; argsort's kind None, "STABLE"
#   or dropped (the keys are unique).
# - Killed since by test_the_canvas_lists_each_pieces_pixels_on_its_blocks_borders (verified by
#   hand): a piece's bottom border row read at h - 2, its border pixels taken above +1, above -2
#   or at >= -1 (the box's pixels outside the piece are -1).
