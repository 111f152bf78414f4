"""EXIF/XMP reading on real DJI, P4 RTK and senseFly files; hostile and corrupt input."""

import warnings

import pytest

from waterway_gui.core.errors import SurveyError, WaterwayWarning
from waterway_gui.core.survey.metadata import parse_xmp, read_image_meta
from waterway_gui.core.survey.reader import camera_from_meta, exposure_from_meta, read_survey


def test_mavic_mini_zero_gimbal_quirk(real_data):
    meta = read_image_meta(real_data / "dji_mavic_mini_ilkeston" / "DJI_0753.JPG")
    x = exposure_from_meta(meta)
    assert (x.lat, x.lon) == pytest.approx((52.9532197, -1.3252408), abs=1e-6)
    assert x.pitch == -90.0 and x.yaw == pytest.approx(174.4)
    assert any("firmware quirk" in w for w in x.warnings)
    assert x.rel_alt == pytest.approx(107.7)
    cam = camera_from_meta(meta)
    # 4.49 mm on the 6.17 mm wide 4000x3000 sensor (sensor table); the 16:9 still keeps the full width.
    assert cam.fx == pytest.approx(4.49 / 6.17 * 4000) and "sensor table" in cam.source


def test_p4rtk_tiff_xmp_rtk_and_dewarp_scaled_to_image(real_data):
    meta = read_image_meta(real_data / "dji_p4rtk_tuniu_river" / "images" / "100_0005_0018.tif")
    x = exposure_from_meta(meta)
    assert x.rtk_flag == 50
    assert x.std_h < 0.02 and x.std_v == pytest.approx(0.02382)
    assert (x.yaw, x.pitch) == pytest.approx((92.9, -60.0))
    assert x.lon == pytest.approx(120.9517016)
    cam = camera_from_meta(meta)
    assert (cam.width, cam.height) == (1368, 912)
    assert cam.fx == pytest.approx(3657.02 / 4, rel=1e-6)
    assert cam.cx == pytest.approx((2736 - 4.03) / 4 - 0.5, rel=1e-6)
    assert cam.k1 == pytest.approx(-0.267098)


def test_p4rtk_jpeg_matches_tiff(real_data):
    d = real_data / "dji_p4rtk_tuniu_river"
    a = exposure_from_meta(read_image_meta(d / "images" / "100_0005_0136.tif"))
    b = exposure_from_meta(read_image_meta(d / "images_jpeg" / "100_0005_0136.jpg"))
    assert (a.lat, a.lon, a.yaw, a.pitch) == pytest.approx((b.lat, b.lon, b.yaw, b.pitch), abs=1e-7)


def test_sensefly_camera_elements(real_data):
    meta = read_image_meta(real_data / "sensefly_tiny" / "tiny_drone_image_2.jpg")
    assert float(meta.xmp["Yaw"]) == pytest.approx(283.955017)
    x = exposure_from_meta(meta)
    assert x.std_h == pytest.approx(5.118, abs=1e-3)
    assert x.pitch == pytest.approx(-90 + 3.328363, abs=1e-5)


def test_real_survey_reads_in_time_order(real_data):
    s = read_survey(real_data / "dji_mavic_mini_ilkeston")
    assert s.names == sorted(s.names)
    assert s.crs.epsg == 32630
    assert s.ground_z == pytest.approx(199.9, abs=0.2)


def test_hostile_xmp_entity_expansion_rejected(tmp_path):
    bomb = (b'<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 '
            b'"&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">]><x:xmpmeta xmlns:x="adobe:ns:meta/">'
            b'&lol2;</x:xmpmeta>')
    with pytest.raises(SurveyError, match="unsafe"):
        parse_xmp(bomb)


def test_hostile_xmp_inside_jpeg_is_named(tmp_path):
    from PIL import Image

    img = tmp_path / "evil.jpg"
    xmp = (b'<!DOCTYPE x [<!ENTITY a "aaaaaaaaaa">]><x:xmpmeta xmlns:x="adobe:ns:meta/">&a;'
           b'</x:xmpmeta>')
    Image.new("RGB", (8, 8)).save(img, xmp=xmp)
    with pytest.raises(SurveyError) as err:
        read_image_meta(img)
    assert "evil.jpg" in str(err.value)


def test_corrupt_and_gps_less_images(tmp_path, sim_small):
    import shutil

    from PIL import Image

    folder = tmp_path / "survey"
    folder.mkdir()
    for p in sorted((sim_small / "before").glob("*.JPG"))[:3]:
        shutil.copy(p, folder)
    (folder / "broken.jpg").write_bytes(b"\xff\xd8\xff\xe0not a jpeg at all")
    Image.new("RGB", (528, 396)).save(folder / "nogps.jpg")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", WaterwayWarning)
        s = read_survey(folder)
    assert len(s.exposures) == 3
    assert set(s.skipped) == {"broken.jpg", "nogps.jpg"}
    text = " ".join(str(w.message) for w in caught)
    assert "broken.jpg" in text and "nogps.jpg" in text and "no GPS" in text


def test_folder_without_usable_images(tmp_path):
    (tmp_path / "a.jpg").write_bytes(b"junk")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        with pytest.raises(SurveyError, match="no usable image"):
            read_survey(tmp_path)
