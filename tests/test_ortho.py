"""DOM accuracy against the simulator's truth, GeoTIFF structure, seam error, real frames."""

import json

import numpy as np
import pytest
import rasterio
from rasterio.vrt import WarpedVRT

from waterway_gui.core.errors import MosaicError
from waterway_gui.core.georef.blocks import make_ground, survey_seams
from waterway_gui.core.georef.registration import block_shifts
from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaic
from waterway_gui.core.survey.reader import read_survey


def _dom_vs_truth(dom_path, truth_path):
    with rasterio.open(dom_path) as ds, rasterio.open(truth_path) as t:
        with WarpedVRT(t, crs=ds.crs, transform=ds.transform, width=ds.width, height=ds.height,
                       resampling=rasterio.enums.Resampling.bilinear) as v:
            ref = v.read().mean(axis=0)
        dom = ds.read().mean(axis=0)
        valid = ds.read_masks(1) > 0
    sh = block_shifts(ref, dom, valid, 128)
    return np.hypot(sh[:, 2], sh[:, 3])


@pytest.fixture(scope="module")
def exact_dom(sim_exact, tmp_path_factory):
    s = read_survey(sim_exact / "before")
    out = tmp_path_factory.mktemp("dom") / "dom.tif"
    poses = s.poses()
    res = survey_mosaic(s, poses, make_ground(s), out, footprints=out.with_suffix(".geojson"))
    return s, poses, out, res


def test_dom_with_exact_pos_matches_truth(exact_dom, sim_exact):
    _, _, out, _ = exact_dom
    d = _dom_vs_truth(out, sim_exact / "truth" / "before_ortho.tif")
    assert len(d) > 30
    assert np.median(d) < 0.5 and np.percentile(d, 90) < 0.5


def test_geotiff_structure(exact_dom):
    s, _, out, res = exact_dom
    with rasterio.open(out) as ds:
        assert ds.crs.to_epsg() == s.crs.epsg == 32649
        assert ds.transform.a == pytest.approx(res.grid.gsd) and ds.transform.e == pytest.approx(-res.grid.gsd)
        assert ds.profile["tiled"] and ds.count == 3
        assert ds.overviews(1), "internal overviews missing"
        mask = ds.read_masks(1)
        assert 0.3 < (mask > 0).mean() < 0.98, "nodata must be masked, coverage not everywhere"
        assert rasterio.enums.MaskFlags.per_dataset in ds.mask_flag_enums[0]
    fps = json.loads(out.with_suffix(".geojson").read_text())
    assert len(fps["features"]) == len(s.exposures)


def test_seam_error_exact_below_half_pixel(exact_dom):
    s, poses, _, _ = exact_dom
    rep = survey_seams(s, poses, make_ground(s))
    assert rep.pairs_measured >= 10
    assert rep.p95_px < 0.75 and rep.median_px < 0.5


def test_seam_error_raw_pos_is_several_pixels(sim_small):
    s = read_survey(sim_small / "before")
    rep = survey_seams(s, s.poses(), make_ground(s))
    assert rep.median_px > 3.0
    assert rep.pairs_too_few >= 0 and rep.count > 100


def test_missing_dem_is_a_clear_error(sim_small, tmp_path):
    s = read_survey(sim_small / "before")
    with pytest.raises(MosaicError, match="cannot read DEM"):
        make_ground(s, dem=tmp_path / "nope.tif")


def test_dem_relief_displacement(tmp_path):
    """Over terrain the DEM-based DOM matches truth; a flat plane shows relief displacement."""
    from waterway_gui.core.sim.simulate import PosErrorModel, simulate

    from .conftest import small_config

    simulate(tmp_path, small_config(errors=PosErrorModel.zero(), terrain=True, n_strips=2, frames_per_strip=3))
    s = read_survey(tmp_path / "before")
    poses = s.poses()
    truth = tmp_path / "truth" / "before_ortho.tif"
    flat = survey_mosaic(s, poses, make_ground(s), tmp_path / "flat.tif", MosaicOptions(balance=False))
    dem = survey_mosaic(s, poses, make_ground(s, dem=tmp_path / "truth" / "dem.tif"), tmp_path / "dem.tif",
                        MosaicOptions(balance=False), grid=flat.grid)
    d_dem = _dom_vs_truth(dem.path, truth)
    d_flat = _dom_vs_truth(flat.path, truth)
    assert np.percentile(d_dem, 90) < 0.6
    assert np.percentile(d_flat, 90) > 2 * np.percentile(d_dem, 90)


def test_real_mavic_mini_frame_lands_north_up_at_its_gps(real_data, tmp_path):
    import warnings

    import cv2

    from waterway_gui.core.errors import WaterwayWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        s = read_survey(real_data / "dji_mavic_mini_ilkeston")
    poses = s.poses()
    res = survey_mosaic(s, poses, make_ground(s), tmp_path / "mm.tif", MosaicOptions(gsd=0.5),
                        include=[0, 1])
    with rasterio.open(res.path) as ds:
        assert ds.crs.to_epsg() == 32630 and ds.transform.e < 0 < ds.transform.a
        cx, cy = ds.xy(ds.height // 2, ds.width // 2)
        rgb = np.moveaxis(ds.read(), 0, 2)
    assert np.hypot(cx - (poses[0].C[0] + poses[1].C[0]) / 2, cy - (poses[0].C[1] + poses[1].C[1]) / 2) < 60
    # The frame is rotated by its yaw (~174 deg): its content appears upside down in the DOM.
    img = cv2.cvtColor(cv2.imread(str(s.exposures[0].path)), cv2.COLOR_BGR2RGB)
    assert rgb.shape[0] > 100 and img.shape[1] == 4000
    cv2.imwrite(str(tmp_path / "mm.png"), rgb[..., ::-1])


def test_output_crs_cgcs2000_gauss_kruger_lands_where_utm_lands(exact_dom, sim_exact, tmp_path):
    """A DOM built in EPSG:4547 (CGCS2000 3-degree GK, CM 114 E) reprojects onto the UTM DOM."""
    s_utm, _, utm_path, _ = exact_dom
    s = read_survey(sim_exact / "before", crs_epsg=4547)
    res = survey_mosaic(s, s.poses(), make_ground(s), tmp_path / "gk.tif")
    with rasterio.open(res.path) as gk:
        assert gk.crs.to_epsg() == 4547
    d = _dom_vs_truth(utm_path, res.path)
    assert len(d) > 20 and np.median(d) < 0.5


def test_geographic_output_crs_is_computed_in_its_gauss_kruger_zone(sim_small):
    """EPSG:4490 output: the survey is computed in the CGCS2000 3-degree zone of its longitude."""
    s = read_survey(sim_small / "before", crs_epsg=4490)
    lon = np.mean([x.lon for x in s.exposures])
    assert s.crs.epsg == 4534 + (round(lon / 3) * 3 - 75) // 3 == 4547


def test_unsupported_geographic_crs_is_refused_clearly(sim_small):
    from waterway_gui.core.errors import SurveyError

    with pytest.raises(SurveyError, match="neither a projected CRS"):
        read_survey(sim_small / "before", crs_epsg=4214)


def test_dom_reprojected_to_cgcs2000_geographic_lands_where_utm_lands(exact_dom, tmp_path):
    """The EPSG:4490 deliverable of a DOM: same place (block shifts against the UTM DOM), same
    coverage, tiled with a mask and overviews."""
    from waterway_gui.core.deliver.exports import reproject_raster

    _, _, utm_path, _ = exact_dom
    geo = tmp_path / "dom_epsg4490.tif"
    reproject_raster(utm_path, geo, 4490, rasterio.enums.Resampling.bilinear)
    with rasterio.open(geo) as g, rasterio.open(utm_path) as u:
        assert g.crs.to_epsg() == 4490 and g.crs.is_geographic
        assert g.profile["tiled"] and g.overviews(1)
        assert abs(g.res[0] * 111_000 * np.cos(np.radians(30)) - u.res[0]) < 0.3 * u.res[0]
        lat = np.radians((g.bounds.bottom + g.bounds.top) / 2)
        px_m2 = g.res[0] * 111_320 * np.cos(lat) * g.res[1] * 110_574
        cover_g = (g.read_masks(1) > 0).sum() * px_m2
        cover_u = (u.read_masks(1) > 0).sum() * u.res[0] * u.res[1]
        assert abs(cover_g - cover_u) < 0.03 * cover_u, (cover_g, cover_u)
    d = _dom_vs_truth(utm_path, geo)
    assert len(d) > 20 and np.median(d) < 0.5


def test_cli_ortho_with_cgcs2000_geographic_output(sim_small, tmp_path, capsys):
    """``ortho --crs EPSG:4490``: the DOM in its GK zone and its EPSG:4490 copy beside it."""
    from waterway_gui.cli import main

    out = tmp_path / "dom.tif"
    assert main(["ortho", str(sim_small / "before"), "--out", str(out), "--crs", "EPSG:4490"]) == 0
    with rasterio.open(out) as gk, rasterio.open(tmp_path / "dom_epsg4490.tif") as geo:
        assert gk.crs.to_epsg() == 4547 and geo.crs.to_epsg() == 4490
        lon, lat = geo.xy(geo.height // 2, geo.width // 2)
        assert 113.5 < lon < 114.5 and 29.5 < lat < 30.5
    assert "EPSG:4490" in capsys.readouterr().out


def test_plane_warp_lattice_matches_per_cell_projection():
    """Over a plane, warp_frame interpolates the image coordinates from a lattice every 8 cells:
    on a tilted, yawed, distorted 20 MP-class pose its pixels match a remap through the camera
    model evaluated at every cell (within 1 DN on a smooth image), and so does its validity."""
    import cv2

    from waterway_gui.core.ortho.rectify import Grid, warp_frame
    from waterway_gui.core.survey.camera import Camera
    from waterway_gui.core.survey.ground import GroundPlane
    from waterway_gui.core.survey.pose import Pose

    cam = Camera(1600, 1200, 1350.0, 1350.0, 803.5, 597.0, k1=-0.08, k2=0.03, p1=1e-4, p2=-2e-4)
    pose = Pose.from_dji(500.0, 800.0, 120.0, yaw=33.0, pitch=-82.0, roll=2.5)
    ground = GroundPlane(0.0)
    yy, xx = np.mgrid[0:cam.height, 0:cam.width].astype(np.float32)
    img = np.dstack([127 + 100 * np.sin(xx / 37.0 + k) * np.cos(yy / 23.0 - k) for k in (0.0, 1.0, 2.0)])
    img = img.astype(np.uint8)
    grid = Grid(32650, 380.0, 920.0, 0.08, 3000, 3000)
    window = (317, 241, 1733, 1519)
    pix, valid = warp_frame(img, pose, cam, ground, grid, window, as_float=False)

    col0, row0, w, h = window
    e, n = grid.cell_centres(col0, row0, w, h)
    u, v, front = pose.project(cam, np.stack([e, n, np.zeros_like(e)], axis=-1))
    ok = front & (u >= -0.5) & (v >= -0.5) & (u <= cam.width - 0.5) & (v <= cam.height - 0.5)
    ref = cv2.remap(img, u.astype(np.float32), v.astype(np.float32), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    assert 0.3 < ok.mean() < 0.95                      # the window holds both frame and outside
    assert (valid != ok).sum() <= 0.0005 * ok.sum()    # the edge, within a lattice's rounding
    both = valid & ok
    assert np.abs(pix[both].astype(int) - ref[both]).max() <= 1


def test_devignette_is_the_float_product_rounded():
    """The flat-field correction by OpenCV strips equals convertScaleAbs(img * flat) in float32
    (rounded, saturated at 255) on every pixel of a frame whose height is no multiple of a strip."""
    import cv2

    from waterway_gui.core.ortho.compose import devignette, flat_field
    from waterway_gui.core.survey.camera import Camera

    cam = Camera(997, 701, 900.0, 900.0, 498.0, 350.0)
    flat = flat_field(cam, (-0.35, -0.1))
    assert flat.max() > 1.3                            # corners brightened: some saturate
    img = np.random.default_rng(3).integers(0, 256, (701, 997, 3), dtype=np.uint8)
    expected = cv2.convertScaleAbs(img.astype(np.float32) * flat[..., None])
    assert np.array_equal(devignette(img, flat), expected)


def test_flat_field_is_the_radial_model_at_every_pixel():
    """The flat field 1/V(r) equals the model exp(-(a r^2 + b r^4)) evaluated in float64 at every
    pixel of a full grid, r from the principal point over half the diagonal (float32 rounding)."""
    from waterway_gui.core.ortho.compose import flat_field
    from waterway_gui.core.survey.camera import Camera

    cam = Camera(997, 701, 900.0, 900.0, 501.3, 347.8)
    a, b = -0.35, -0.1
    v, u = np.mgrid[0:cam.height, 0:cam.width].astype(np.float64)
    r2 = ((u - cam.cx) ** 2 + (v - cam.cy) ** 2) / (0.5 * np.hypot(cam.width, cam.height)) ** 2
    expected = np.exp(-(a * r2 + b * r2 * r2))
    flat = flat_field(cam, (a, b))
    assert flat.shape == (cam.height, cam.width) and flat.dtype == np.float32
    assert np.abs(flat / expected - 1).max() < 2e-6
    assert flat[round(cam.cy), round(cam.cx)] == pytest.approx(1.0, abs=1e-5) and flat[0, 0] > 1.3


@pytest.mark.parametrize("child", [False, True], ids=["in-process", "child-process"])
def test_dom_copied_beside_the_next_work_is_the_same_cog(exact_dom, tmp_path, monkeypatch, child):
    """A DOM whose COG copy is left to an executor (the DOM step composes the next epoch
    meanwhile) is, once the copy is done, the same COG as one copied at once, and no scratch
    raster is left; cancelled, or aborted (the step failed), before its copy ran, it leaves
    neither DOM nor scratch. Both ways a copy runs: in this process, and in a low-priority child."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from waterway_gui.core.errors import Cancelled
    from waterway_gui.core.ortho import overviews
    from waterway_gui.core.progress import Progress

    if child:
        monkeypatch.setattr(overviews, "IN_PROCESS_MAX_PX", 0)
    s, poses, ref_path, _ = exact_dom
    ground = make_ground(s)
    with ThreadPoolExecutor(1) as ex:
        res = survey_mosaic(s, poses, ground, tmp_path / "later.tif", cog_executor=ex)
        assert res.pending is not None
        assert res.pending.result() > 0
    with rasterio.open(ref_path) as a, rasterio.open(res.path) as b:
        assert b.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"
        assert b.overviews(1) == a.overviews(1) and b.compression == a.compression
        assert np.array_equal(a.read(), b.read()) and np.array_equal(a.read_masks(1), b.read_masks(1))
        for k in range(len(a.overviews(1))):
            with rasterio.open(ref_path, overview_level=k) as ao, rasterio.open(res.path, overview_level=k) as bo:
                assert np.array_equal(ao.read(), bo.read())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["later.tif"]

    for stop in ("cancel", "abort"):
        gate = threading.Event()
        progress = Progress()
        with ThreadPoolExecutor(1) as ex:
            ex.submit(gate.wait, 60)                     # the copy queues behind this
            res = survey_mosaic(s, poses, ground, tmp_path / f"{stop}.tif", progress=progress, cog_executor=ex)
            progress.token.cancel() if stop == "cancel" else res.pending.abort()
            gate.set()
            with pytest.raises(Cancelled):
                res.pending.result()
        assert sorted(p.name for p in tmp_path.iterdir()) == ["later.tif"]


def test_blends_are_the_plain_float_formulas():
    """The tile blends (OpenCV products, reused buffers) give exactly the values of the plain
    numpy formulas: one frame times its gains, rounded and saturated, 0 outside it; several
    frames feathered by their distance to nadir, divided by the weights where covered, with
    cells outside every frame (inf - inf) left at 0."""
    import cv2

    from waterway_gui.core.ortho.compose import feathered, gained

    rng = np.random.default_rng(11)
    h, w = 301, 257
    xx = np.mgrid[0:h, 0:w][1].astype(np.float32)
    for _ in range(20):
        pix = [rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for _ in range(3)]
        gains = [rng.uniform(0.6, 1.7, 3) for _ in range(3)]
        valid = [xx < 120, (xx > 90) & (xx < 200), xx > 180]
        valid[1][:40] = False                          # a strip inside frame 1 only
        valid[0][:40] = valid[2][:40] = False          # ... and cells outside every frame
        expected = cv2.convertScaleAbs(pix[0].astype(np.float32) * gains[0].astype(np.float32))
        expected[~valid[0]] = 0
        assert np.array_equal(gained(pix[0], valid[0], gains[0]), expected)

        dists = []
        for k, c in enumerate((60.0, 150.0, 230.0)):
            d = np.abs(xx - c) * np.float32(0.05) + np.float32(rng.uniform(0, 0.1))
            d[~valid[k]] = np.inf
            dists.append(d)
        dmin = np.minimum.reduce(dists)
        acc, wsum = np.zeros((h, w, 3), np.float32), np.zeros((h, w), np.float32)
        for p, v, g, d in zip(pix, valid, gains, dists):
            with np.errstate(invalid="ignore"):
                wgt = np.clip(1.0 - (d - dmin) / np.float32(0.3), 0.0, 1.0)
            wgt[~v] = 0.0
            acc += p * (wgt[..., None] * g.astype(np.float32))
            wsum += wgt
        cov = wsum > 0
        np.divide(acc, wsum[..., None], out=acc, where=cov[..., None])
        out, covered = feathered(list(zip(pix, valid, gains)), dists, 0.3)
        assert np.array_equal(covered, cov) and not cov[:40].any() and cov[40:].all()
        assert np.array_equal(out, cv2.convertScaleAbs(acc))
