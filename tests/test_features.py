"""Features from a reduced decode: a real DJI frame (Mavic Mini, 4000 x 2250, the camera's own
JPEG) decoded at 1/2, 1/4 or 1/8 by libjpeg's DCT scaling holds the means of the full decode's
r x r blocks (computed here with numpy), and gives SIFT features at the positions the full
decode downscaled (the way before) gives them, without an offset between the two chains'
pixel-centre conventions (a resize to a rounded size shifted them by 0.3 feature pixels)."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from waterway_gui.core.errors import SurveyError
from waterway_gui.core.georef.blocks import ImageLoader
from waterway_gui.core.georef.matching import MatchOptions, detect_features, frame_features

FRAME = "dji_mavic_mini_ilkeston/DJI_0753.JPG"


def _loader(path, width: int, height: int) -> ImageLoader:
    survey = SimpleNamespace(exposures=[SimpleNamespace(path=path)],
                             camera=SimpleNamespace(width=width, height=height))
    return ImageLoader(survey)


@pytest.mark.parametrize("max_dim,factor", [(1400, 2), (900, 4), (450, 8), (4000, 1)])
def test_reduced_grey_decode_is_the_area_reduction_of_the_full_frame(real_data, max_dim, factor):
    path = real_data / FRAME
    loader = _loader(path, 4000, 2250)
    grey, size = loader.grey(0, max_dim)
    assert size == (4000, 2250)
    assert grey.shape == (-(-2250 // factor), -(-4000 // factor))
    full = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2GRAY).astype(float)
    h, w = 2250 // factor, 4000 // factor                 # the whole blocks
    ref = full[:h * factor, :w * factor].reshape(h, factor, w, factor).mean(axis=(1, 3))
    diff = np.abs(grey[:h, :w] - ref)
    assert diff.mean() < 0.5 and np.percentile(diff, 99) < 1.5
    assert loader.decodes == 0          # nothing decoded at full size, nothing cached


@pytest.mark.parametrize("options", [MatchOptions(), MatchOptions(max_dim=900, n_features=4000)])
def test_features_of_a_reduced_decode_sit_where_the_full_decode_puts_them(real_data, options):
    loader = _loader(real_data / FRAME, 4000, 2250)
    full = detect_features(loader(0), options)          # the full decode, downscaled (as before)
    reduced = frame_features(loader, 0, options)
    assert len(reduced.uv) > 0.95 * len(full.uv) > 1000
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(full.desc, reduced.desc, k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < 0.7 * m[1].distance]
    assert len(good) > 0.6 * len(full.uv)
    d = np.array([reduced.uv[m.trainIdx] - full.uv[m.queryIdx] for m in good])
    near = d[np.hypot(*d.T) < 8]                        # the same feature, not a repeated texture
    assert len(near) > 0.95 * len(good)
    scale = 4000 / options.max_dim                      # full-frame pixels per feature pixel
    # Measured: median 0.05 / 0.08 feature px, mean offset 0.002 (0.3 with a rounded size).
    assert np.median(np.hypot(*near.T)) < 0.15 * scale
    assert np.all(np.abs(near.mean(axis=0)) < 0.02 * scale), "no offset between the conventions"


def test_a_frame_not_of_the_cameras_size_falls_back_to_its_full_pixels(real_data):
    loader = _loader(real_data / FRAME, 5472, 3078)     # the survey says another camera
    grey, size = loader.grey(0, 1400)
    assert size == (4000, 2250) and grey.shape == (2250, 4000)


def test_a_truncated_frame_is_refused_by_name(real_data, tmp_path):
    cut = tmp_path / "cut.JPG"
    cut.write_bytes((real_data / FRAME).read_bytes()[:200_000])
    with pytest.raises(SurveyError, match="cut.JPG"):
        _loader(cut, 4000, 2250).grey(0, 1400)


def _texture(width: int, height: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    small = rng.integers(0, 255, (height // 8 + 1, width // 8 + 1), dtype=np.uint8)
    grey = cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
    return cv2.merge([grey, np.flipud(grey), np.fliplr(grey)])


def test_frames_a_reduced_decode_would_misplace_are_read_whole(tmp_path):
    """An odd-sized JPEG turned by its EXIF orientation (OpenCV turns it after reducing, so its
    blocks leave the full decode's), and a PNG (reduced by bilinear resampling, not the DCT):
    both are read at full size, as they are."""
    from PIL import Image

    rgb = _texture(1001, 563)
    turned = tmp_path / "turned.jpg"
    exif = Image.Exif()
    exif[0x0112] = 3
    Image.fromarray(rgb).save(turned, quality=95, exif=exif)
    png = tmp_path / "frame.png"
    cv2.imwrite(str(png), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    upright = tmp_path / "upright.jpg"
    Image.fromarray(rgb).save(upright, quality=95)
    for path in (turned, png):
        grey, size = _loader(path, 1001, 563).grey(0, 250)
        assert grey.shape == (563, 1001) and size == (1001, 563), path.name
        full = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        assert np.array_equal(grey, full), path.name
        # Turned by the EXIF orientation as the colour decode is (3: half a turn), and nearly the
        # colour decode made grey (JPEG's luma, or libpng's, against the luma of the colours).
        colour = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2GRAY)
        d = np.abs(grey.astype(int) - colour)
        assert d.mean() < 0.6 and (d > 1).mean() < 0.01, (path.name, d.mean(), (d > 1).mean())
        upright_grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(int)
        expected = np.rot90(upright_grey, 2) if path == turned else upright_grey
        assert np.abs(grey - expected).mean() < 3, path.name
    grey, size = _loader(upright, 1001, 563).grey(0, 250)
    assert grey.shape == (141, 251) and size == (1001, 563)      # 1/4, rounded up


def test_ground_patches_sample_only_the_box_they_need_as_the_whole_frame_would(real_data):
    """Tie patches are sampled from the part of the frame they cover (grey and float made of
    that box only): on a real frame and its own POS, patches inside, across and beyond the
    frame's edges equal those sampled from the whole frame (the previous way) within 0.01 DN,
    -1 beyond the frame."""
    import warnings

    from waterway_gui.core.errors import WaterwayWarning
    from waterway_gui.core.georef.blocks import make_ground
    from waterway_gui.core.georef.matching import _ground_patches, _patch_pixels
    from waterway_gui.core.survey.ground import ground_points
    from waterway_gui.core.survey.reader import read_survey

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        s = read_survey(real_data / "dji_mavic_mini_ilkeston")
    pose, ground = s.poses()[0], make_ground(s)
    image = ImageLoader(s)(0)
    # Ground points of a grid over the frame, spread about its centre to 1.8 times: patches
    # inside the frame, across its edges and beyond them.
    uu, vv = np.meshgrid(np.linspace(0.1, 0.9, 7) * s.camera.width, np.linspace(0.1, 0.9, 5) * s.camera.height)
    pts = ground_points(pose, s.camera, ground, uu.ravel(), vv.ravel())[:, :2]
    middle = ground_points(pose, s.camera, ground, np.array([s.camera.width / 2]), np.array([s.camera.height / 2]))
    centres = middle[:, :2] + 1.8 * (pts - middle[:, :2])
    for step, size, angle in ((0.05, 31, 0.0), (0.1, (21, 41), 0.7)):
        got = _ground_patches(image, pose, s.camera, ground, centres, step, size, angle)
        # The same pixels sampled from the whole frame (the previous way).
        pu, pv = _patch_pixels(pose, s.camera, ground, centres, step, size, angle)
        cols = pu.shape[-1]
        ref = cv2.remap(image.astype(np.float32), pu.reshape(-1, cols).astype(np.float32),
                        pv.reshape(-1, cols).astype(np.float32), cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0).reshape(got.shape)
        inside = (ref >= 0).mean()
        assert 0.1 < inside < 0.9                  # patches within, across and beyond the frame
        assert np.abs(got - ref).max() < 0.01
        assert np.array_equal(got == -1.0, ref == -1.0)
