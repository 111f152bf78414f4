"""The after DOM on the before grid, against second implementations: GDAL's warper for the
affine view, scipy's grid interpolator for the local shift field."""

import numpy as np
import pytest
import rasterio
from rasterio.enums import Resampling
from rasterio.transform import from_origin
from rasterio.vrt import WarpedVRT
from rasterio.windows import Window
from scipy.interpolate import RegularGridInterpolator

from waterway_gui.core.change.coreg import AffineView, _field_shift, read_warped

GSD = 0.1


@pytest.fixture(scope="module")
def after(tmp_path_factory):
    """A smooth textured 3-band DOM (so that bilinear resampling is well defined) with a nodata
    border, and the before grid it is seen on: shifted and slightly rotated."""
    import cv2

    rng = np.random.default_rng(5)
    h, w = 700, 900
    bands = np.stack([cv2.resize(rng.uniform(0, 255, (h // 16, w // 16)).astype(np.float32), (w, h),
                                 interpolation=cv2.INTER_CUBIC) for _ in range(3)])
    path = tmp_path_factory.mktemp("coreg") / "after.tif"
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(
            path, "w", driver="GTiff", width=w, height=h, count=3, dtype="uint8", crs="EPSG:32649",
            transform=from_origin(500000, 3400000, GSD, GSD), tiled=True, blockxsize=256, blockysize=256) as ds:
        ds.write(np.clip(bands, 0, 255).astype(np.uint8))
        mask = np.zeros((h, w), np.uint8)
        mask[20:-30, 25:-15] = 255
        ds.write_mask(mask)
    before_transform = (from_origin(500000 + 3.33, 3400000 - 2.71, GSD, GSD)
                        * rasterio.Affine.rotation(0.4))
    return path, before_transform


def test_affine_view_samples_what_gdal_warps(after):
    path, dst_transform = after
    with rasterio.open(path) as src:
        view = AffineView(src, dst_transform, 800, 600)
        with WarpedVRT(src, crs=src.crs, transform=dst_transform, width=800, height=600,
                       resampling=Resampling.bilinear, add_alpha=True) as vrt:
            for win in (Window(0, 0, 800, 600), Window(100, 50, 300, 200), Window(700, 500, 100, 100)):
                a, ok = view.sample(win)
                ref = vrt.read([1, 2, 3], window=win).astype(np.float32)
                ref_ok = vrt.read(4, window=win) > 0
                # Validity: the same cells, but for those whose source lies within a pixel of
                # the mask's edge (GDAL and the view round the edge differently).
                import cv2

                inner = cv2.erode(ref_ok.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
                outer = cv2.dilate(ref_ok.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
                assert ok[inner].all() and not ok[~outer].any()
                assert inner.sum() > 0.3 * inner.size
                err = np.abs(a - ref)[:, inner]
                assert err.mean() < 0.6 and err.max() <= 2.0, (win, err.mean(), err.max())


def test_local_shift_field_is_bilinear_and_clamped_as_scipy_interpolates_it(after):
    path, dst_transform = after
    block = 64
    rng = np.random.default_rng(2)
    field = rng.normal(0, 1.5, (600 // block, 800 // block, 2))
    gh, gw = field.shape[:2]
    centres_y, centres_x = (np.arange(gh) + 0.5) * block, (np.arange(gw) + 0.5) * block
    win = Window(40, 30, 700, 520)
    rows = np.arange(30, 550) + 0.5
    cols = np.arange(40, 740) + 0.5
    yy, xx = np.meshgrid(np.clip(rows, centres_y[0], centres_y[-1]), np.clip(cols, centres_x[0], centres_x[-1]),
                         indexing="ij")
    for k, got in enumerate(_field_shift(field, win, block)):
        ref = RegularGridInterpolator((centres_y, centres_x), field[..., k])((yy, xx))
        assert np.abs(got - ref).max() < 1e-4
    with rasterio.open(path) as src:
        view = AffineView(src, dst_transform, 800, 600)
        a, ok = read_warped(view, win, field, block)
        # The same cells sampled at the shifted positions one by one through the affine map.
        dx, dy = (RegularGridInterpolator((centres_y, centres_x), field[..., k])((yy, xx)) for k in range(2))
        x, y = np.meshgrid(cols, rows)
        u, v = ~src.transform * dst_transform * (x + dx, y + dy)
        data = src.read().astype(np.float64)
        sel = ok & (u > 1) & (v > 1) & (u < src.width - 2) & (v < src.height - 2)
        uu, vv = u[sel] - 0.5, v[sel] - 0.5
        i0, j0 = np.floor(vv).astype(int), np.floor(uu).astype(int)
        ty, tx = vv - i0, uu - j0
        ref = (data[:, i0, j0] * (1 - ty) * (1 - tx) + data[:, i0, j0 + 1] * (1 - ty) * tx
               + data[:, i0 + 1, j0] * ty * (1 - tx) + data[:, i0 + 1, j0 + 1] * ty * tx)
        assert sel.sum() > 0.5 * sel.size
        assert np.abs(a[:, sel] - ref).max() < 0.05


def test_cells_beyond_the_after_rasters_edge_are_invalid(tmp_path):
    """An after DOM valid everywhere, seen on a grid that reaches past all four of its edges:
    the cells GDAL's warper leaves empty are invalid in the view too."""
    import cv2

    rng = np.random.default_rng(8)
    h, w = 300, 400
    path = tmp_path / "full.tif"
    with rasterio.open(path, "w", driver="GTiff", width=w, height=h, count=3, dtype="uint8", crs="EPSG:32649",
                       transform=from_origin(500000, 3400000, GSD, GSD)) as ds:
        ds.write(rng.integers(0, 255, (3, h, w), dtype=np.uint8))
    grid = from_origin(500000 - 5.05, 3400000 + 4.95, GSD, GSD) * rasterio.Affine.rotation(0.3)
    with rasterio.open(path) as src:
        view = AffineView(src, grid, 520, 420)
        with WarpedVRT(src, crs=src.crs, transform=grid, width=520, height=420, resampling=Resampling.bilinear,
                       add_alpha=True) as vrt:
            ref_ok = vrt.read(4) > 0
        _, ok = view.sample(Window(0, 0, 520, 420))
    inner = cv2.erode(ref_ok.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    outer = cv2.dilate(ref_ok.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert ok[inner].all() and not ok[~outer].any()
    assert (~ref_ok).sum() > 0.2 * ref_ok.size and ok.sum() == pytest.approx(ref_ok.sum(), rel=0.01)


def _pair_with_a_known_field(real_data, folder, overviews: bool):
    """A real frame's pixels as the before DOM, and the after DOM its content moved by a known
    smooth field (sx, sy) (px); with the DOMs' 2x and 4x overviews or none."""
    import cv2

    img = cv2.cvtColor(cv2.imread(str(real_data / "dji_mavic_mini_ilkeston/DJI_0753.JPG")), cv2.COLOR_BGR2RGB)
    before = img[100:2148, 1000:3048]
    h, w = before.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)

    def field(x, y):
        return 1.5 * np.sin(2 * np.pi * x / 1600) + 0.5, 1.0 * np.cos(2 * np.pi * y / 1300) - 0.3

    sx, sy = field(xx, yy)
    after = cv2.remap(before, xx - sx, yy - sy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    paths = []
    for name, rgb in (("before", before), ("after", after)):
        path = folder / f"{name}.tif"
        with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(
                path, "w", driver="GTiff", width=w, height=h, count=3, dtype="uint8", crs="EPSG:32630",
                transform=from_origin(600000, 5870000, 0.05, 0.05), tiled=True, blockxsize=256, blockysize=256,
                compress="deflate", photometric="RGB") as ds:
            ds.write(np.moveaxis(rgb, 2, 0))
            ds.write_mask(np.full((h, w), 255, np.uint8))
        if overviews:
            with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True), rasterio.open(path, "r+") as ds:
                ds.build_overviews([2, 4], Resampling.average)
        paths.append(path)
    return paths, field


@pytest.mark.parametrize("overviews", [True, False])
def test_local_shift_field_recovers_a_known_field_on_real_imagery(real_data, tmp_path, overviews):
    """The local field as detect measures it (on both DOMs' half-resolution overviews where they
    have them, else at full resolution) against the field the after DOM was made with, at
    every cell centre. Measured: median / p95 error 0.147 / 0.29 px from the overviews, 0.124 /
    0.22 px at full resolution (there the shifts before the field's clean-up are within 0.058
    px, from the overviews within 0.154 px)."""
    from waterway_gui.core.change import ChangeOptions
    from waterway_gui.core.change.coreg import assemble_field, field_windows
    from waterway_gui.core.change.tasks import DetectContext, _state, close_all, field_window

    (before, after), field = _pair_with_a_known_field(real_data, tmp_path, overviews)
    with rasterio.open(before) as ds:
        vrt_args = dict(crs=ds.crs, transform=ds.transform, width=ds.width, height=ds.height,
                        resampling=Resampling.bilinear, add_alpha=True)
        h, w = ds.height, ds.width
    ctx = DetectContext(str(before), str(after), vrt_args, ChangeOptions())
    block = ChangeOptions().field_block
    try:
        assert (_state(ctx).half is not None) == overviews
        wins = field_windows(h, w, block)
        got = assemble_field(h, w, block, wins, [field_window(ctx, (win, block, 8.0)) for win in wins])
    finally:
        close_all()
    cy, cx = np.mgrid[0:got.shape[0], 0:got.shape[1]]
    tx, ty = field((cx + 0.5) * block, (cy + 0.5) * block)
    err = np.hypot(got[..., 0] - tx, got[..., 1] - ty)
    assert np.median(err) < 0.2 and np.percentile(err, 95) < 0.35, (np.median(err), np.percentile(err, 95))
