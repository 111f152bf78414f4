"""Scenes from real imagery: the builder is seeded and carries real pixels; the DOM geometry
measure against the true orthophoto recovers known shifts and distortions; a survey rendered from
the real DSIFN tiles reads back and its DOM from the true poses is sub-half-pixel (the floor)."""

import json
import warnings

import cv2
import numpy as np
import pytest
import rasterio

from waterway_gui.core.errors import WaterwayWarning
from waterway_gui.core.georef.blocks import make_ground
from waterway_gui.core.ortho.mosaic import MosaicOptions, survey_mosaic
from waterway_gui.core.sim.evaluate import dom_geometry_error, survey_with_true_pos
from waterway_gui.core.sim.realscene import build_real_scene, recipe_sources
from waterway_gui.core.sim.scene import GRASS, TREE, WATER, SceneLayout, colourise, fractal_noise
from waterway_gui.core.sim.simulate import Faults, SimConfig, simulate
from waterway_gui.core.survey.reader import read_survey

CELL = 0.2
SHAPE = (2000, 2000)   # 16 patch slots: room for all ten DSIFN tiles


def _scene(real_data, seed, epoch=0, river=True):
    layout = SceneLayout(SHAPE[1] * CELL, SHAPE[0] * CELL, river_width=60.0, seed=seed) if river else None
    return build_real_scene(recipe_sources("dsifn", real_data), SHAPE, CELL, seed, epoch, layout)


def test_scene_is_seeded(real_data):
    a, b, c = _scene(real_data, 5), _scene(real_data, 5), _scene(real_data, 6)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.cls, b.cls)
    assert a.placements == b.placements
    assert np.abs(a.rgb.astype(int) - c.rgb.astype(int)).mean() > 10
    after = _scene(real_data, 5, epoch=1)
    assert [(p["row"], p["col"], p["turn"], p["flip"]) for p in after.placements] == \
        [(p["row"], p["col"], p["turn"], p["flip"]) for p in a.placements]
    assert all("/B/" in p["source"] for p in after.placements)
    assert after.changed.any() and not a.changed.any()


def test_scene_carries_real_pixels(real_data):
    """Away from the feathered borders a patch is its source tile, upsampled and oriented; land
    has the sources' statistics; the river is smooth water marked WATER."""
    s = _scene(real_data, 5, river=False)
    assert len({p["source"] for p in s.placements}) == 10, "each DSIFN tile used"
    for p in s.placements:
        r0, c0, t = p["row"], p["col"], p["size"]
        if r0 < 0 or c0 < 0 or r0 + t > SHAPE[0] or c0 + t > SHAPE[1]:
            continue
        inner = (slice(r0 + 40, r0 + t - 40), slice(c0 + 40, c0 + t - 40))
        src = cv2.cvtColor(cv2.imread(p["source"]), cv2.COLOR_BGR2RGB)
        want = np.rot90(cv2.resize(src, (t, t), interpolation=cv2.INTER_CUBIC), p["turn"])
        want = want[:, ::-1] if p["flip"] else want
        got = s.rgb[inner].astype(float)
        assert np.abs(got - want[40:-40, 40:-40]).mean() < 1.0
        break
    else:
        pytest.fail("no patch fully on land inside the scene")
    srcs = np.stack([cv2.imread(str(x.before)) for x in recipe_sources("dsifn", real_data)])
    s = _scene(real_data, 5)
    land = s.cls != WATER
    assert 0.05 < (~land).mean() < 0.3
    assert abs(s.rgb[land].std() - srcs.std()) < 0.2 * srcs.std()
    assert abs(s.rgb[land].mean() - srcs.mean()) < 0.1 * srcs.mean()
    assert s.rgb[s.cls == WATER].std() < 0.5 * s.rgb[land].std()


def _write(path, rgb, transform):
    with rasterio.open(path, "w", driver="GTiff", width=rgb.shape[1], height=rgb.shape[0], count=3,
                       dtype="uint8", crs="EPSG:32649", transform=transform) as ds:
        ds.write(np.moveaxis(rgb, 2, 0))


@pytest.fixture(scope="module")
def truth_ortho(tmp_path_factory):
    """A textured truth orthophoto (the synthetic scene's colours), 0.25 m cells, 800 x 800."""
    cell, shape = 0.25, (800, 800)
    cls = np.where(fractal_noise(np.random.default_rng(1), shape, cell, (20, 8)) > 0.3, TREE, GRASS)
    rgb = colourise(cls.astype(np.uint8), cell, 2)
    path = tmp_path_factory.mktemp("geom") / "truth.tif"
    transform = rasterio.Affine(cell, 0.0, 500000.0, 0.0, -cell, 3300000.0)
    _write(path, rgb, transform)
    return path, rgb, transform


def test_dom_geometry_error_known_shift(truth_ortho, tmp_path):
    path, rgb, transform = truth_ortho
    dx, dy = 2.3, -1.4
    dom = cv2.warpAffine(rgb, np.float32([[1, 0, dx], [0, 1, dy]]), rgb.shape[1::-1],
                         flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    _write(tmp_path / "dom.tif", dom, transform)
    e = dom_geometry_error(tmp_path / "dom.tif", path)
    assert e["blocks"] > 100 and e["matched_fraction"] > 0.95
    assert e["offset_px"] == pytest.approx([dx, dy], abs=0.1)
    assert e["raw"]["median"] == pytest.approx(np.hypot(dx, dy), abs=0.1)
    assert e["shape"]["p95"] < 0.2 and e["local"]["p95"] < 0.2
    same = dom_geometry_error(path, path)
    assert same["raw"]["p95"] < 0.05, "no bias at zero shift"


def test_dom_geometry_error_half_pixel_offset(truth_ortho, tmp_path):
    """A DOM half a pixel off the truth both ways (where phase correlation's sub-pixel peak errs
    most): the refined block shifts read the offset and no spurious local or shape error."""
    path, rgb, transform = truth_ortho
    dom = cv2.warpAffine(rgb, np.float32([[1, 0, 0.5], [0, 1, 0.5]]), rgb.shape[1::-1],
                         flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    _write(tmp_path / "dom.tif", dom, transform)
    e = dom_geometry_error(tmp_path / "dom.tif", path)
    assert e["offset_px"] == pytest.approx([0.5, 0.5], abs=0.02)
    assert e["shape"]["p95"] < 0.05 and e["local"]["p95"] < 0.05, e


def test_dom_geometry_error_sees_a_shifted_quadrant(truth_ortho, tmp_path):
    path, rgb, transform = truth_ortho
    dom = rgb.copy()
    moved = cv2.warpAffine(rgb, np.float32([[1, 0, 5.0], [0, 1, 0]]), rgb.shape[1::-1],
                           borderMode=cv2.BORDER_REFLECT)
    dom[:400, :400] = moved[:400, :400]
    _write(tmp_path / "dom.tif", dom, transform)
    e = dom_geometry_error(tmp_path / "dom.tif", path)
    assert e["shape"]["p95"] > 2.0
    assert e["local"]["pairs"] > 100


def test_real_texture_survey_true_pose_floor(real_data, tmp_path):
    """Rendered from the DSIFN tiles with one frame's camera turned 90° (the POS not): reads back;
    the truth records the turn; the DOM from the true poses over the true ground is within half a
    pixel of the true orthophoto everywhere, and the DSIFN labels make the truth change mask."""
    cfg = SimConfig(n_strips=2, frames_per_strip=3, scale=0.1, seed=4, texture="dsifn",
                    texture_dir=str(real_data), faults=Faults(yaw_turn_frames={1: 90.0}))
    simulate(tmp_path, cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        s = read_survey(tmp_path / "before")
    assert len(s.exposures) == 6
    truth = json.loads((tmp_path / "truth" / "before_poses.json").read_text())
    turn = (truth[1]["true"]["yaw"] - truth[1]["recorded"]["yaw"] + 180) % 360 - 180
    assert turn == pytest.approx(90.0, abs=10.0)
    scene = json.loads((tmp_path / "truth" / "scene.json").read_text())
    ts = survey_with_true_pos(s, tmp_path / "truth" / "before_poses.json")
    out = tmp_path / "dom.tif"
    survey_mosaic(ts, ts.poses(), make_ground(ts, scene["ground_z"]), out, MosaicOptions(overviews=()))
    e = dom_geometry_error(out, tmp_path / "truth" / "before_ortho.tif")
    assert e["blocks"] > 100 and e["matched_fraction"] > 0.9
    assert e["shape"]["p95"] <= 0.5 and e["local"]["p95"] <= 0.5
    with rasterio.open(tmp_path / "truth" / "change_mask.tif") as ds:
        assert 0.01 < ds.read(1).mean() < 0.5
