"""POS CSV import: DMS strings, aliases, broken rows, round trip of the refined POS format."""

import warnings

import numpy as np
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


# --- What the mutation bench found unguarded (bench/mutation.py waterway_gui/core/survey/pos.py) ---

def _table(tmp_path, text: str, name: str = "pos.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _broken(tmp_path, text: str) -> str:
    """The warning of a table whose rows after the first are broken (the first is good)."""
    with pytest.warns(WaterwayWarning) as rec:
        read_pos_csv(_table(tmp_path, text))
    assert len(rec) == 1
    return str(rec[0].message)


@pytest.mark.parametrize("text,message", [
    ("", "empty"), ("  ", "empty"), ("abc", "not an angle: 'abc'"), ("inf", "not finite: 'inf'"),
    ("30 deg 60' 0\" N", "minutes and seconds must be below 60: "),
    ("113 deg 55' 60\" E", "minutes and seconds must be below 60: "),
])
def test_parse_angle_says_why(text, message):
    with pytest.raises(ValueError) as exc:
        parse_angle(text)
    assert str(exc.value).startswith(message)


def test_parse_angle_just_below_sixty():
    assert parse_angle("30 deg 59' 59.99\" N") == pytest.approx(30 + 59 / 60 + 59.99 / 3600)


@pytest.mark.parametrize("header,bad", [
    ("Latitude", "95"), ("Longitude", "-180.5"), ("Altitude", "1e400"), ("Altitude", "100 N"),
    ("GimbalYawDegree", "400"), ("GimbalPitchDegree", "x"), ("GimbalRollDegree", "nan"),
    ("Omega", "361"), ("Phi", "-361"), ("Kappa", "1e9"), ("Horizontal_Accuracy", "0"),
    ("RtkStdLon", "-0.1"), ("RtkStdLat", "0"), ("RtkStdHgt", "inf"), ("Accuracy_Att", "-1"),
    ("Ground_Elevation", "-2000"),
])
def test_a_bad_cell_names_its_column_as_the_header_spells_it(tmp_path, header, bad):
    others = {"Latitude": "30.1", "Longitude": "114.2"}
    extra = ["Omega", "Phi", "Kappa"] if header in ("Omega", "Phi", "Kappa") else [header]   # read as a set
    cols = ["Image"] + list(others) + [c for c in extra if c not in others]
    good = {**{c: "1.0" for c in extra}, **others}
    row = lambda values: ",".join([values.pop("Image")] + [values[c] for c in cols[1:]])  # noqa: E731
    text = ",".join(cols) + "\n" + row({"Image": "a.jpg", **good}) + "\n" + row({"Image": "b.jpg", **good, header: bad}) + "\n"
    message = _broken(tmp_path, text)
    assert f"1 broken row(s) skipped (line 3: column {header}: " in message


def test_domain_ends_are_inside_and_zero_sigma_is_not(tmp_path):
    table = read_pos_csv(_table(tmp_path, "image,lat,lon,alt\na.jpg,-90,-180,-1000\nb.jpg,90,180,100000\n"))
    assert (table["a.jpg"].lat, table["a.jpg"].lon, table["a.jpg"].alt) == (-90.0, -180.0, -1000.0)
    assert (table["b.jpg"].lat, table["b.jpg"].lon, table["b.jpg"].alt) == (90.0, 180.0, 100000.0)
    message = _broken(tmp_path, "image,lat,lon,std_h\na.jpg,1,2,0.5\nb.jpg,1,2,0\n")
    assert "column std_h: 0 is not positive" in message
    message = _broken(tmp_path, "image,lat,lon\na.jpg,1,2\nb.jpg,90.5,2\n")
    assert "column lat: 90.5 is outside -90..90" in message
    message = _broken(tmp_path, "image,lat,lon,alt\na.jpg,1,2,3\nb.jpg,1,2,1e400\n")
    assert "column alt: '1e400' is not a finite number" in message


def test_every_field_of_a_row_is_read(tmp_path):
    text = ("Image Name,GPS Latitude,GPS Longitude,Absolute Altitude,Yaw,Pitch,Roll,Std_V,Std_Att,Ground_Z\n"
            "C:\\DCIM\\100MEDIA\\a.jpg,30.1,114.2,120.5,12.5,-89.0,0.5,0.25,0.75,22.0\n")
    r = read_pos_csv(_table(tmp_path, text))["a.jpg"]
    assert r.image == "a.jpg"
    assert (r.lat, r.lon, r.alt, r.yaw, r.pitch, r.roll) == (30.1, 114.2, 120.5, 12.5, -89.0, 0.5)
    assert (r.std_h, r.std_v, r.std_att, r.ground_z) == (None, 0.25, 0.75, 22.0)


def test_rtk_sigmas_east_and_north_make_the_horizontal_one(tmp_path):
    text = ("image,lat,lon,RtkStdLon,RtkStdLat,std_h\n"
            "a.jpg,1,2,0.03,0.04,\nb.jpg,1,2,0.03,0.04,0.5\nc.jpg,1,2,,0.04,\nd.jpg,1,2,0.03,,\n"
            "e.jpg,1,2,,0.04,0.5\n")
    t = read_pos_csv(_table(tmp_path, text))
    assert t["a.jpg"].std_h == pytest.approx(0.05 / np.sqrt(2))      # hypot(0.03, 0.04) / sqrt 2
    assert t["b.jpg"].std_h == 0.5 and t["e.jpg"].std_h == 0.5       # a horizontal sigma given wins
    assert t["c.jpg"].std_h is None and t["d.jpg"].std_h is None     # one of the two: none


@pytest.mark.parametrize("opk,dji", [
    ((0.0, 0.0, 0.0), (0.0, -90.0, 0.0)),      # nadir, image top to grid north
    ((0.0, 0.0, 30.0), (-30.0, -90.0, 0.0)),   # kappa turns the image counter-clockwise
    ((0.0, 0.0, -150.0), (150.0, -90.0, 0.0)),
    ((10.0, 0.0, 0.0), (0.0, -80.0, 0.0)),     # omega tilts the view towards north
])
def test_omega_phi_kappa_tables_give_the_dji_angles(tmp_path, opk, dji):
    text = "image,lat,lon,omega,phi,kappa\na.jpg,1,2,{},{},{}\n".format(*opk)
    r = read_pos_csv(_table(tmp_path, text))["a.jpg"]
    assert (r.yaw, r.pitch, r.roll) == pytest.approx(dji, abs=1e-9)


@pytest.mark.parametrize("opk", [(0.0, 0.0, 45.0), (0.0, 10.0, 0.0), (5.0, -7.0, 20.0), (-3.0, 2.0, 170.0)])
def test_omega_phi_kappa_give_the_same_camera(tmp_path, opk):
    """The DJI angles read from an omega/phi/kappa row rotate the camera as omega/phi/kappa do
    (R = Rx(omega) Ry(phi) Rz(kappa), camera z towards the viewer)."""
    from waterway_gui.core.survey.pose import rotation_from_dji

    def rot(axis: int, deg: float) -> np.ndarray:
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m

    text = "image,lat,lon,omega,phi,kappa\na.jpg,1,2,{},{},{}\n".format(*opk)
    r = read_pos_csv(_table(tmp_path, text))["a.jpg"]
    want = rot(0, opk[0]) @ rot(1, opk[1]) @ rot(2, opk[2]) @ np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(rotation_from_dji(r.yaw, r.pitch, r.roll), want, atol=1e-9)


def test_yaw_column_wins_over_omega_phi_kappa_and_missing_ones_are_zero(tmp_path):
    text = "image,lat,lon,yaw,pitch,roll,omega,phi,kappa\na.jpg,1,2,12,-88,1,4,5,6\nb.jpg,1,2,,,,,,30\n"
    t = read_pos_csv(_table(tmp_path, text))
    assert (t["a.jpg"].yaw, t["a.jpg"].pitch, t["a.jpg"].roll) == (12.0, -88.0, 1.0)
    assert (t["b.jpg"].yaw, t["b.jpg"].pitch, t["b.jpg"].roll) == pytest.approx((-30.0, -90.0, 0.0))


def test_short_rows_blank_lines_and_missing_coordinates(tmp_path):
    text = "image,lat,lon,alt,yaw\na.jpg,30.1,114.2\n\n,,,\nb.jpg,30.2,114.3,100\nc.jpg,30.1,,100\n"
    with pytest.warns(WaterwayWarning, match="line 6: missing image name or coordinates"):
        t = read_pos_csv(_table(tmp_path, text))
    assert sorted(t) == ["a.jpg", "b.jpg"]
    assert t["a.jpg"].alt is None and t["a.jpg"].yaw is None and t["b.jpg"].alt == 100.0


def test_warning_lists_three_broken_rows_and_points_at_the_caller(tmp_path):
    from waterway_gui.core.survey import pos

    text = "image,lat,lon\na.jpg,1,2\n" + "".join(f"b{k}.jpg,95,2\n" for k in range(4))
    with pytest.warns(WaterwayWarning) as rec:
        read_pos_csv(_table(tmp_path, text))
    message = str(rec[0].message)
    assert f"{tmp_path / 'pos.csv'}: 4 broken row(s) skipped (line 3: " in message
    assert message.count("; line ") == 2 and "line 5: column lat" in message and "line 6" not in message
    assert rec[0].filename != pos.__file__           # the caller's line, not the reader's


def test_no_usable_row_says_which_were_broken(tmp_path):
    path = _table(tmp_path, "image,lat,lon\n" + "".join(f"b{k}.jpg,95,2\n" for k in range(4)))
    with pytest.raises(PosError) as exc:
        read_pos_csv(path)
    assert str(exc.value) == (f"{path}: no usable row (4 broken: line 2: column lat: 95 is outside -90..90; "
                              "line 3: column lat: 95 is outside -90..90; line 4: column lat: 95 is outside -90..90)")
    path = _table(tmp_path, "image,lat,lon\n\n", "header.csv")
    with pytest.raises(PosError) as exc:
        read_pos_csv(path)
    assert str(exc.value) == f"{path}: no usable row"


@pytest.mark.parametrize("content,message", [
    ("", "empty file"),
    ("image,lat,lon\na.jpg,1,2\nb.jpg,1,2\na.jpg,3,4\n", "image a.jpg is listed twice (lines 2 and 4)"),
    ("foo,lat\n1,2\n", "missing column(s) image, lon in header ['foo', 'lat']"),
    ("image,lat,lon\na.jpg,1,2\nb.jpg," + "x" * 200_000 + ",2\n", "malformed CSV at line 3 (field larger than field limit"),
    ("image,lat,lon\na.jpg,1\x00,2\n", "not a text CSV file (NUL bytes)"),
])
def test_table_errors_name_the_file_and_the_problem(tmp_path, content, message):
    path = _table(tmp_path, content)
    with pytest.raises(PosError) as exc:
        read_pos_csv(path)
    assert exc.value.path == path and str(exc.value).startswith(f"{path}: {message}")


@pytest.mark.parametrize("width,cut", [(4, False), (196, False), (197, True), (400, True)])
def test_a_long_header_is_cut_in_the_message(tmp_path, width, cut):
    header = ["x" * width]                   # str(header) is width + 4 characters long
    path = _table(tmp_path, ",".join(header) + "\n1\n")
    with pytest.raises(PosError) as exc:
        read_pos_csv(path)
    shown = str(header)[:200] + "..." if cut else str(header)
    assert str(exc.value).endswith(f"missing column(s) image, lat, lon in header {shown}")


def test_unreadable_and_not_text_files(tmp_path, monkeypatch):
    from waterway_gui.core.survey import pos

    with pytest.raises(PosError) as exc:
        read_pos_csv(tmp_path)
    assert exc.value.path == tmp_path and exc.value.reason == "cannot read (Is a directory)"
    latin = tmp_path / "latin.csv"
    latin.write_bytes("image,lat,lon\né.jpg,1,2\n".encode("latin-1"))
    with pytest.raises(PosError) as exc:
        read_pos_csv(latin)
    assert exc.value.path == latin and exc.value.reason == "not a text CSV file"
    ok = _table(tmp_path, "\ufeffimage;lat;lon\na.jpg;1;2\n", "bom.csv")     # Excel's UTF-8 BOM
    monkeypatch.setattr(pos, "MAX_POS_BYTES", ok.stat().st_size)
    assert list(read_pos_csv(ok)) == ["a.jpg"]                              # at the limit: read
    monkeypatch.setattr(pos, "MAX_POS_BYTES", ok.stat().st_size - 1)
    with pytest.raises(PosError) as exc:
        read_pos_csv(ok)
    assert exc.value.path == ok and exc.value.reason == f"file too large ({ok.stat().st_size} bytes)"


def test_delimiters_are_comma_semicolon_or_tab_whatever_the_cells_hold(tmp_path):
    """DMS cells hold spaces and quotes: a sniffer free to pick any delimiter would split there."""
    rows = ["image;lat;lon;alt", "a.jpg;8 deg 17' 39.30\" S;115 deg 27' 42.59\" E;120",
            "b.jpg;8 deg 17' 40.30\" S;115 deg 27' 43.59\" E;121"]
    t = read_pos_csv(_table(tmp_path, "\n".join(rows) + "\n"))
    assert t["a.jpg"].lat == pytest.approx(-(8 + 17 / 60 + 39.30 / 3600)) and t["b.jpg"].alt == 121.0
    t = read_pos_csv(_table(tmp_path, "image\tlat\tlon\na.jpg\t1\t2\n", "tab.csv"))
    assert (t["a.jpg"].lat, t["a.jpg"].lon) == (1.0, 2.0)


def test_refined_pos_writes_empty_cells_for_unknowns_and_plain_newlines(tmp_path):
    write_pos_csv(tmp_path / "r.csv", [PosRecord("a.jpg", 29.9, 113.9, 122.5, 1.5, -89.5, 0.25)])
    raw = (tmp_path / "r.csv").read_bytes()
    assert b"\r" not in raw and raw.endswith(b",,,\n")
    back = read_pos_csv(tmp_path / "r.csv")["a.jpg"]
    assert (back.std_h, back.std_v, back.std_att, back.ground_z) == (None, None, None, None)
