"""POS CSV import: DMS strings, aliases, broken rows, round trip of the refined POS format."""

import warnings

import pytest

from waterway_gui.core.errors import PosError, WaterwayWarning
from waterway_gui.core.survey.pos import PosRecord, parse_angle, read_pos_csv, write_pos_csv


@pytest.mark.parametrize("text,value", [
    ("8 deg 17' 39.30\" S", -(8 + 17 / 60 + 39.30 / 3600)),
    ("115 deg 27' 42.59\" E", 115 + 27 / 60 + 42.59 / 3600),
    ("-1.25", -1.25), ("30°10'0\"N", 30 + 10 / 60),
])
def test_parse_angle(text, value):
    assert parse_angle(text) == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize("text", ["", "nan", "abc", "12 deg x"])
def test_parse_angle_rejects(text):
    with pytest.raises(ValueError):
        parse_angle(text)


def test_real_exiftool_csv(real_data):
    with warnings.catch_warnings():
        warnings.simplefilter("error", WaterwayWarning)
        table = read_pos_csv(real_data / "pos_tables" / "dji_mini4pro_agung_exiftool.csv")
    assert len(table) > 1000
    r = table["DJI_20251002120847_0345_D.JPG"]
    assert r.lat == pytest.approx(-(8 + 17 / 60 + 39.30 / 3600))
    assert r.pitch == -80.0 and r.yaw == pytest.approx(-90.1)


def test_real_broken_rows_skipped_with_warning(real_data):
    path = real_data / "pos_tables" / "dji_mini4pro_agung_exiftool_broken_rows.csv"
    with pytest.warns(WaterwayWarning, match="broken row"):
        table = read_pos_csv(path)
    assert not any("MISSING_COORDS" in k for k in table)
    assert any("POOR_SHARPNESS" in k for k in table)


def test_missing_columns_and_garbage(tmp_path):
    p = tmp_path / "pos.csv"
    p.write_text("foo,bar\n1,2\n")
    with pytest.raises(PosError, match="missing column"):
        read_pos_csv(p)
    p.write_bytes(b"\x00\xff\xfe binary")
    with pytest.raises(PosError):
        read_pos_csv(p)


def test_nan_row_is_broken(tmp_path):
    p = tmp_path / "pos.csv"
    p.write_text("Image;Latitude;Longitude;Altitude\na.jpg;30.1;114.2;120\nb.jpg;nan;114.2;120\n"
                 "c.jpg;30.1;114.2;inf\n")
    with pytest.warns(WaterwayWarning, match="2 broken"):
        table = read_pos_csv(p)
    assert list(table) == ["a.jpg"]


def test_refined_pos_round_trip(tmp_path):
    recs = [PosRecord("a.jpg", 29.97512345678, 113.9301234567, 122.5, 1.5, -89.5, 0.25, 0.1, 0.2, 0.05, 22.0)]
    write_pos_csv(tmp_path / "r.csv", recs)
    back = read_pos_csv(tmp_path / "r.csv")["a.jpg"]
    assert (back.lat, back.lon) == pytest.approx((recs[0].lat, recs[0].lon), abs=1e-9)
    assert (back.yaw, back.pitch, back.roll, back.std_h) == pytest.approx((1.5, -89.5, 0.25, 0.1))
    assert back.ground_z == pytest.approx(22.0)
