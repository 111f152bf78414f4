"""The region passes by row blocks (on worker processes or here) against a whole-image labelling
by scipy: the same final mask and the same regions, whatever the blocks and the executor."""

import json

import cv2
import numpy as np
import pytest
import rasterio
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
