"""The region passes by row blocks (on worker processes or here) against a whole-image labelling
by scipy: the same final mask and the same regions, whatever the blocks and the executor."""

import json

import cv2
import isal.isal_zlib as isal_zlib
import numpy as np
import pytest
import rasterio
import shapely
from rasterio.transform import from_origin
from scipy import ndimage

from waterway_gui.core.change import ChangeOptions
from waterway_gui.core.change import regions as rg
from waterway_gui.core.change.detect import apply_threshold
from waterway_gui.core.compute import Compute

H, W, GSD = 700, 500, 0.1


def _magnitude():
    """D with shapes across row block borders, a U joined only below the blocks it starts in,
    a too-small blob, an unseeded blob (below the threshold but above the grow level) and an
    unanalysed stripe."""
    rng = np.random.default_rng(3)
    d = rng.gamma(2.0, 2.0, (H, W)).astype(np.float32)          # background around 4 DN
    yy, xx = np.mgrid[:H, :W]
    d[(yy - 128) ** 2 + (xx - 100) ** 2 < 40 ** 2] = 60          # a disc across a block border
    d[100:420, 300:320] = 45                                     # a bar over three blocks
    d[150:400, 380:395] = 50                                     # a U: two legs ...
    d[400:415, 380:470] = 50                                     # ... joined at the bottom
    d[150:400, 455:470] = 50
    d[560:566, 60:66] = 80                                       # too small (36 px < 100)
    d[520:580, 200:260] = 14                                     # unseeded: grow level only
    d[600:690, 100:180] = 70
    d[:, 240:246] = -1.0                                         # not analysed
    return d


def _run(tmp_path, d, gsd=GSD):
    run = tmp_path / "run"
    run.mkdir()
    prof = dict(driver="GTiff", width=W, height=H, count=1, crs="EPSG:32650",
                transform=from_origin(600000, 3300000, gsd, gsd), tiled=True, blockxsize=256, blockysize=256)
    with rasterio.open(run / "change_magnitude.tif", "w", dtype="float32", nodata=-1.0, **prof) as ds:
        ds.write(d, 1)
        ds.update_tags(method="difference", unit="DN")
    with rasterio.open(run / "change_mask.tif", "w", dtype="uint8", nodata=255, **prof) as ds:
        ds.write(np.where(d < 0, 255, 0).astype(np.uint8), 1)
    return run


def _whole_image(d, opts, thr):
    """The same rule on the whole image at once: grow mask, opened and closed, labelled with
    8-connectivity, regions with min area and a quarter of it seeded."""
    valid = d >= 0
    low = thr * opts.hysteresis
    m = ((d > low) & valid).astype(np.uint8)
    r, c = opts.morph_radius_px, max(opts.close_radius_px, int(round(opts.merge_m / (2 * GSD))))
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * c + 1,) * 2))
    lab, n = ndimage.label((m > 0) & valid, structure=np.ones((3, 3)))
    min_px = opts.min_area_m2 / GSD ** 2
    final = np.zeros_like(valid)
    areas = []
    for k in range(1, n + 1):
        sel = lab == k
        if sel.sum() >= min_px and (d[sel] > thr).sum() >= max(1, min_px / 4):
            final |= sel
            areas.append(sel.sum() * GSD ** 2)
    return final, sorted(areas)


@pytest.mark.parametrize("workers", [1, 2])
def test_row_block_regions_match_a_whole_image_labelling(tmp_path, monkeypatch, workers):
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)        # 6 row blocks of 128 rows
    assert len(rg.row_blocks(H, W)) == 6
    d = _magnitude()
    run = _run(tmp_path, d)
    opts = ChangeOptions(method="difference", min_area_m2=1.0, morph_radius_px=2, close_radius_px=3,
                         merge_m=0.2, hysteresis=0.5)
    res = apply_threshold(run, 20.0, opts, compute=Compute(workers=workers))
    final, areas = _whole_image(d, opts, 20.0)
    with rasterio.open(run / "change_mask.tif") as ds:
        mask = ds.read(1)
    assert (mask == 255).sum() == (d < 0).sum()
    assert ((mask == 1) == final).all()
    # disc, bar, U (one region though its legs meet only three blocks down), the last block;
    # not the small blob, not the unseeded one.
    assert len(res.regions) == len(areas) == 4
    assert sorted(r.area_m2 for r in res.regions) == pytest.approx(areas, rel=0.01)
    assert res.common_area_m2 == pytest.approx((d >= 0).sum() * GSD ** 2)
    with rasterio.open(run / "change_color.tif") as ds:
        classes, table, nodata = ds.read(1), ds.colormap(1), ds.nodata
    # Class numbers 1..n exactly on the final mask, each the class of its D between the bounds.
    assert ((classes > 0) == final).all()
    bounds = json.loads((run / "change_legend.json").read_text())["bounds"]
    want = np.clip(np.digitize(d[final], bounds), 1, len(bounds) - 1)
    assert np.array_equal(classes[final], want)
    # No change is the nodata value (a TIFF colour table has no alpha): clear in every viewer.
    assert nodata == 0 and all(table[k][3] == 255 for k in range(1, len(bounds)))
    doc = json.loads((run / "changes.geojson").read_text())
    assert len(doc["features"]) == 4
    assert res.changed_area_m2 == pytest.approx(final.sum() * GSD ** 2)


def test_component_polygons_equal_tracing_the_whole_block():
    """Tracing each kept component on its bounding box gives, bit for bit, the polygons of
    tracing the whole block (GDAL's polygonize over the region ids), on a block with a ring
    around another region, a ring around a piece of its own region, diagonal contacts, a
    dropped component and a tilted transform."""
    from rasterio.features import shapes
    from shapely import unary_union
    from shapely.geometry import shape

    m = np.zeros((90, 300), np.uint8)
    m[10:60, 10:60] = 1
    m[20:50, 20:50] = 0
    m[30:40, 30:40] = 1                     # inside the ring: another region ...
    m[10:60, 100:150] = 1
    m[20:50, 110:140] = 0
    m[30:40, 120:130] = 1                   # ... and a piece of the ring's own region
    m[70, 200] = m[71, 201] = m[72, 202] = 1  # touching at corners only: one component
    m[5:15, 250:290] = 1                    # dropped (not kept)
    m[80:90, 0:300] = 1                     # across the block
    n, lab = cv2.connectedComponents(m, connectivity=8, ltype=cv2.CV_32S)
    gid = np.zeros(n, np.int32)
    for label in range(1, n):
        ys, xs = np.nonzero(lab == label)
        gid[label] = 0 if xs.min() == 250 else (7 if 100 <= xs.min() < 150 else 10 + label)
    transform = rasterio.Affine(0.0537, 0.0011, 612345.678, 0.0009, -0.0541, 3298765.4321)
    ids = gid[lab]
    want: dict = {}
    for g, v in shapes(ids, mask=ids > 0, transform=transform, connectivity=8):
        want.setdefault(int(v), []).append(shape(g))
    got = rg.component_polygons(lab, gid, transform)
    assert sorted(got) == sorted(want) and len(want) == 5
    assert 7 in got and len(got[7]) == 2
    for v in want:
        assert unary_union(got[v]).normalize().wkb == unary_union(want[v]).normalize().wkb, v


def test_row_blocks_are_whole_rows_of_tiles_where_that_keeps_them_small():
    """Row blocks cover the raster once, in order; 512-row multiples (a COG's tile rows, each
    decoded once by a pass over D's COG) where that stays within twice STRIP_PIXELS, else about
    STRIP_PIXELS each, never under 128 rows."""
    for width, height in ((11075, 11598), (15260, 18661), (31000, 2000), (60000, 700), (500, 700)):
        blocks = rg.row_blocks(height, width)
        assert blocks[0][0] == 0 and blocks[-1][1] == height
        assert all(a[1] == b[0] for a, b in zip(blocks, blocks[1:]))
        rows = blocks[0][1] - blocks[0][0]
        assert rows >= min(128, height) and (rows * width <= 2 * rg.STRIP_PIXELS or rows == 128 or rows == height)
    assert rg.row_blocks(11598, 11075)[0] == (0, 512)          # a 5 MP bench DOM: tile rows
    assert rg.row_blocks(18661, 15260)[0] == (0, 512)          # the 20 MP whole-run DOM
    assert rg.row_blocks(2000, 31000)[0] == (0, 129)           # 512 rows would be 16 Mpx
    assert rg.row_blocks(700, 60000)[0] == (0, 128)


def test_regions_across_block_borders_without_morphology(tmp_path, monkeypatch):
    """Exact shapes on a flat background, no opening or closing, blocks of 128 rows, 0.5 m
    pixels (the 25 m2 minimum is 100 px exactly): pieces that touch only diagonally across a
    block border are one region (either diagonal), the area and seed rules keep a region at
    exactly their limits and drop one below, each region's area, mean and max D are the whole
    image's though it spans blocks of different D, a one-pixel stem joins across a border, the top class bound is the 99th percentile
    of D over the final mask (to its quarter-DN bin) from every block, and the colour table is
    the legend's colours, opaque, everything else clear (bench/mutation.py found these
    unguarded)."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    gsd = 0.5
    d = np.full((H, W), 2.0, np.float32)
    # two pieces meeting at a single corner pixel on each side of a block border, falling right ...
    d[80:120, 20:40], d[120:128, 39] = 90, 90
    d[128:136, 40], d[136:160, 40:60] = 90, 90
    # ... and falling left
    d[200:250, 121:141], d[240:256, 120] = 30, 30
    d[256:262, 119], d[262:290, 100:120] = 30, 30
    # and a one-pixel stem straight down across a border
    d[600:620, 400:420], d[620:660, 410], d[660:690, 400:420] = 30, 30, 30
    d[300:310, 300:310] = 14                   # 100 px (the minimum) with 25 seeds: kept
    d[300:305, 300:305] = 30
    d[330:340, 300:310] = 14                   # 100 px with 24 seeds: dropped
    d[330:334, 300:306] = 30
    d[360:369, 300:311] = 30                   # 99 px, all seeded: dropped
    d[500:512, 200:260] = 40                   # one region over a border, D 40 above it ...
    d[512:530, 200:260] = 60                   # ... and 60 below
    d[511, 230] = 95                           # its maximum, in the upper block
    run = _run(tmp_path, d, gsd)
    opts = ChangeOptions(method="difference", min_area_m2=25.0, morph_radius_px=0, close_radius_px=0,
                         merge_m=0.0, hysteresis=0.4)
    res = apply_threshold(run, 20.0, opts, compute=Compute(workers=1))
    lab, n = ndimage.label(d > 8.0, structure=np.ones((3, 3)))
    kept = [k for k in range(1, n + 1) if (lab == k).sum() >= 100 and (d[lab == k] > 20.0).sum() >= 25]
    assert len(kept) == 5                      # two corner pairs, the 100 px one, the two-level one, the stem
    want = sorted((float((lab == k).sum() * gsd ** 2), float(d[lab == k].mean()), float(d[lab == k].max()))
                  for k in kept)
    got = sorted((r.area_m2, r.mean_d, r.max_d) for r in res.regions)
    assert [g[0] for g in got] == pytest.approx([w[0] for w in want], abs=1e-9)
    assert np.allclose([g[1:] for g in got], [w[1:] for w in want], rtol=1e-5)
    final = np.isin(lab, kept)
    with rasterio.open(run / "change_mask.tif") as ds:
        assert ((ds.read(1) == 1) == final).all()
    legend = json.loads((run / "change_legend.json").read_text())
    vals = np.sort(d[final])
    p99 = vals[int(np.ceil(0.99 * len(vals))) - 1]
    assert legend["bounds"][0] == pytest.approx(8.0)
    assert legend["bounds"][-1] == pytest.approx(np.floor(p99 * 4) / 4 + 0.25)
    colours = legend["colours"]
    table = rg.class_colormap(np.array(colours))
    assert set(table) == set(range(256))
    assert [table[k] for k in range(1, len(colours) + 1)] == [(c[0], c[1], c[2], 255) for c in colours]
    assert all(table[v] == (0, 0, 0, 0) for v in range(256) if not 1 <= v <= len(colours))


# --- The passes' own figures (what bench/mutation.py found unguarded in the row block tasks) --

def _first_pass(tmp_path, edge_px=2, histogram=True, d_copy=False, levels=None):
    """A 60 x 50 D and its state raster (both DOMs valid but on rows 0-9, a shadow excluded at
    rows 30-34, calm water on a grid decimated by 4 at rows 40-43, columns 20-23), the first
    pass run over two row blocks (then pass 2 at ``levels``, (grow level, seed), over the whole
    raster); the analysed pixels it should mark, by construction."""
    from contextlib import ExitStack
    from dataclasses import replace

    from rasterio.transform import Affine

    from waterway_gui.core.change import masks as mk
    from waterway_gui.core.ortho.cog import RawScratch

    h, w, factor = 60, 50, 4
    rng = np.random.default_rng(7)
    d = rng.integers(0, 250, (h, w)).astype(np.float32)    # whole DN: some exactly at a level
    st = np.full((h, w), mk.STATE_VALID, np.uint8)
    st[:10] = 0
    st[30:35, 10:20] |= mk.STATE_SHADOW
    st[50:55, 30:40] |= mk.STATE_VEGETATION            # another bit: kept, not excluded
    water = np.zeros((h // factor, w // factor), bool)
    water[10, 5] = True
    t = Affine(0.5, 0, 600000, 0, -0.5, 3300000)
    with ExitStack() as stack:
        dr = stack.enter_context(RawScratch(tmp_path / "d", w, h, "float32", "EPSG:32650", t, -1.0))
        sr = stack.enter_context(RawScratch(tmp_path / "state", w, h, "uint8", "EPSG:32650", t))
        copy = stack.enter_context(RawScratch(tmp_path / "copy", w, h, "float32", "EPSG:32650", t, -1.0)) \
            if d_copy else None
        dr.write(d, 0, 0)
        sr.write(st, 0, 0)
        ctx = rg.RegionContext(str(dr.path), str(sr.path), w, h, tuple(t)[:6], edge_px=edge_px,
                               exclude=mk.STATE_SHADOW, water_packed=np.packbits(water.ravel()),
                               water_shape=water.shape, factor=factor, histogram=histogram,
                               d_copy=str(copy.path) if copy else None)
        out = [rg.hist_task(ctx, rows) for rows in ((0, 32), (32, h))]
        with rasterio.open(sr.path) as ds:
            after = ds.read(1)
        copied = None
        if copy is not None:
            with rasterio.open(copy.path) as ds:
                copied = ds.read(1)
        if levels is not None:
            lctx = replace(ctx, low=levels[0], seed=levels[1], bounds=[200.0, 220.0, 240.0, 250.0])
            labels = rg.label_task(lctx, (0, h))
            every = np.arange(labels.n + 1)                 # every piece kept as its own region
            copied = labels, rg.final_task(lctx, ((0, h), every, labels.labels))
    want = np.zeros((h, w), bool)
    want[10 + edge_px:h - edge_px, edge_px:w - edge_px] = True
    want[30:35, 10:20] = False
    want[40:44, 20:24] = False
    return d, st, want, out, after, copied


def test_first_pass_marks_the_analysed_pixels_and_counts_them(tmp_path):
    """Pass 1 marks exactly the analysed pixels (valid, away from the coverage edge by edge_px,
    none of the excluded state bits, off the calm water of the decimated mask), keeps every
    other state bit, and returns their count and D's histogram over them, block by block."""
    from waterway_gui.core.change import masks as mk

    d, st, want, out, after, _ = _first_pass(tmp_path)
    assert ((after & mk.STATE_ANALYSED) > 0).tolist() == want.tolist()
    assert np.array_equal(after & ~np.uint8(mk.STATE_ANALYSED), st)
    hist = sum(h for h, _ in out)
    assert sum(n for _, n in out) == want.sum() == hist.sum()
    assert np.array_equal(hist, np.bincount(rg.bin_of(d[want]), minlength=rg.BINS))
    assert out[0][1] == want[:32].sum() and out[1][1] == want[32:].sum()


def test_first_pass_without_a_histogram_counts_and_copies(tmp_path):
    d, _, want, out, _, copied = _first_pass(tmp_path, edge_px=0, histogram=False, d_copy=True)
    for (hist, n), rows in zip(out, (slice(0, 32), slice(32, None))):
        assert hist.shape == (rg.BINS,) and hist.dtype == np.int64 and not hist.any()
        assert n == want[rows].sum()
    assert np.array_equal(copied, d)


def test_opening_and_closing_of_one_pixel_radius_match_the_whole_image(tmp_path, monkeypatch):
    """The smallest clean-up (radius 1) is applied, not skipped, across row blocks."""
    monkeypatch.setattr(rg, "STRIP_PIXELS", 128 * W)
    d = _magnitude()
    rng = np.random.default_rng(11)
    d[rng.random(d.shape) < 0.02] = 40                   # specks a radius-1 opening removes
    run = _run(tmp_path, d)
    opts = ChangeOptions(method="difference", min_area_m2=0.05, morph_radius_px=1, close_radius_px=1,
                         merge_m=0.0, hysteresis=0.5)
    res = apply_threshold(run, 20.0, opts, compute=Compute(workers=1))
    final, areas = _whole_image(d, opts, 20.0)
    with rasterio.open(run / "change_mask.tif") as ds:
        assert ((ds.read(1) == 1) == final).all()
    assert sorted(r.area_m2 for r in res.regions) == pytest.approx(areas, rel=1e-6)


def test_second_pass_labels_every_piece_of_the_grow_mask_once(tmp_path):
    """Pass 2 (no clean-up): one label per 8-connected piece of D above the grow level on the
    analysed pixels, the background counted nowhere, areas and seeds per label as the pixels
    give them; a block without a piece has no label and one background entry."""
    from scipy import ndimage

    d, _, want, _, _, (labels, out) = _first_pass(tmp_path, edge_px=0, levels=(200.0, 240.0))
    lab, n = ndimage.label((d > 200.0) & want, structure=np.ones((3, 3)))
    assert labels.n == n > 3
    assert labels.area[0] == 0 and labels.area.sum() == ((d > 200.0) & want).sum()
    assert sorted(labels.area[1:]) == sorted(np.bincount(lab.ravel())[1:])
    assert labels.seeds.sum() == ((d > 240.0) & want).sum()
    assert len(labels.area) == len(labels.dsum) == len(labels.dmax) == len(labels.seeds) == n + 1
    assert (d == 240.0).any()                            # a seed is above the seed level, not at it
    # the rows the next blocks join on, and the labels with -1 where nothing is analysed
    grown = (d > 200.0) & want
    assert np.array_equal(labels.first > 0, grown[0]) and np.array_equal(labels.last > 0, grown[-1])
    stored = np.frombuffer(isal_zlib.decompress(labels.labels), "<i4").reshape(d.shape)
    assert np.array_equal(stored == -1, ~want) and np.array_equal(stored > 0, grown)
    # pass 3: the mask (255 not analysed), the classes (a D on a bound in the class above it)
    # and one polygon per region whose areas add up to the changed pixels'
    assert np.array_equal(out.mask, np.where(want, grown.astype(np.uint8), 255))
    assert out.changed == grown.sum() and (d[grown] == 220.0).any() and (d[grown] == 240.0).any()
    assert np.array_equal(out.classes[grown], np.digitize(d[grown], [200.0, 220.0, 240.0]))
    assert not out.classes[~grown].any()
    assert len(out.polygons) == n
    assert sum(shapely.from_wkb(w).area for w, _ in out.polygons) == pytest.approx(grown.sum() * 0.25)
    (tmp_path / "none").mkdir()
    empty, nothing = _first_pass(tmp_path / "none", levels=(1000.0, 1000.0))[5]
    assert nothing.classes is None and nothing.changed == 0 and not nothing.polygons
    assert empty.n == 0 and len(empty.area) == len(empty.dsum) == len(empty.seeds) == 1 and empty.area[0] == 0
