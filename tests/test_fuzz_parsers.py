"""Fuzzing the parsers of untrusted files: XMP packets, POS tables and project files either
return or raise the project's own error types, never anything else."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from waterway_gui.core.errors import PosError, SurveyError, WaterwayError, WaterwayWarning
from waterway_gui.core.project import Project, load_project
from waterway_gui.core.survey.metadata import parse_xmp
from waterway_gui.core.survey.pos import PosRecord, read_pos_csv

# Derandomized: the same 200 inputs on every run, so a failure found once is found again (a CI
# clone has no example database to replay it from).
FUZZ = settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

_XMP_PARTS = [
    '<?xml version="1.0"?>', '<?xml version="1.0" encoding="EUC-JP"?>', '<?xml version="1.0" encoding="bogus"?>',
    '<x:xmpmeta xmlns:x="adobe:ns:meta/">', "</x:xmpmeta>",
    '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">', "</rdf:RDF>",
    '<rdf:Description xmlns:drone-dji="http://www.dji.com/drone-dji/1.0/" drone-dji:GpsLatitude="',
    '"/>', '">', "</rdf:Description>", '<Camera:Yaw xmlns:Camera="http://ns.sensefly.com/Camera/1.0/">',
    "</Camera:Yaw>", '<!DOCTYPE x [<!ENTITY a "b">]>', "&a;", "&#0;", "&#x110000;", "<![CDATA[", "]]>",
    "<!--", "-->", "29.97", "nan", "\x00", "\ufeff", "é", "<", ">", '"', "'",
]
xmp_text = st.lists(st.sampled_from(_XMP_PARTS) | st.text(max_size=12), max_size=30).map("".join)


@FUZZ
@given(st.one_of(xmp_text, xmp_text.map(lambda t: t.encode("utf-8", "surrogatepass")), st.binary(max_size=600)))
@example(b'<?xml version="1.0" encoding="EUC-JP"?><x:xmpmeta xmlns:x="adobe:ns:meta/"/>')
@example(b'<?xml version="1.0" encoding="bogus"?><a/>')
@example(b"<a>" * 5000 + b"</a>" * 5000)
def test_parse_xmp_returns_or_raises_survey_error(packet):
    try:
        values = parse_xmp(packet)
    except SurveyError:
        return
    assert isinstance(values, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in values.items())


_HEADERS = ["image", "Name", "SourceFile", "lat", "Latitude", "GPSLatitude", "lon", "Longitude", "lng", "alt",
            "Altitude", "yaw", "pitch", "roll", "omega", "phi", "kappa", "std_h", "std_e", "std_n", "std_v",
            "std_att", "ground_z", "extra", ""]
_CELLS = ["a.jpg", "b.JPG", "dir/a.jpg", "C:\\x\\b.jpg", "", " ", "0", "-0", "1", "29.97", "113.93", "95", "-181",
          "1e400", "-1e400", "nan", "NaN", "inf", "-1", "0.0", "1e-320", "29 deg 58' 30.5\" N", "29 deg 60' 0\" N",
          "113°55'75\"E", "12 deg x", '"quoted, cell"', "\x00", "é", "\ufeff", "1,5", "abc"]
cell = st.sampled_from(_CELLS) | st.text(max_size=8)
row = st.lists(cell, max_size=12)


@st.composite
def csv_text(draw) -> str:
    sep = draw(st.sampled_from([",", ";", "\t", "|"]))
    newline = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    header = draw(st.lists(st.sampled_from(_HEADERS) | st.text(max_size=6), max_size=12))
    rows = draw(st.lists(row, max_size=8))
    return newline.join(sep.join(r) for r in [header, *rows])


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@FUZZ
@given(st.one_of(csv_text().map(lambda t: t.encode("utf-8", "surrogatepass")), st.binary(max_size=600)))
@example(b"image,lat,lon\n" + b"x" * 200_000 + b",1,2\n")
@example(b"image,lat,lon\na.jpg,1,2\r\nb.jpg,\"3\r4\",5\n")
@example(b"image,lat,lon\na.jpg,1,2\na.jpg,1,2\n")
def test_read_pos_csv_returns_or_raises_pos_error(scratch, data):
    path = scratch / "pos.csv"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WaterwayWarning)
        try:
            table = read_pos_csv(path)
        except PosError:
            return
    assert table and all(isinstance(r, PosRecord) for r in table.values())
    for r in table.values():
        assert -90 <= r.lat <= 90 and -180 <= r.lon <= 180
        assert all(v is None or v > 0 for v in (r.std_h, r.std_v, r.std_att))


json_value = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=10),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=12)
project_doc = st.fixed_dictionaries(
    {"format": st.sampled_from([1, 1.0, 2, "1", None, True])},
    optional={k: json_value for k in ("name", "before", "after", "run_dir", "refine", "gsd", "dem", "threshold",
                                      "weights", "min_area_m2", "normalize", "crs_epsg", "view", "path", "other")})


@FUZZ
@given(st.one_of(project_doc.map(json.dumps), json_value.map(json.dumps), st.binary(max_size=300)))
@example('{"format": 1, "weights": [1, 2, 3]}')
@example(b"\xff\xfe{}")
def test_load_project_returns_or_raises_project_error(scratch, text):
    path = scratch / "p.wwi"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    try:
        proj = load_project(path)
    except WaterwayError:
        return
    assert isinstance(proj, Project) and proj.path == str(path)


def test_load_project_deeply_nested_json(scratch):
    path = scratch / "deep.wwi"
    path.write_text("[" * 100_000)
    with pytest.raises(WaterwayError):
        load_project(path)


@pytest.mark.parametrize("key, value", [("refine", "kalman"), ("datum", "wgs84"), ("change_method", "ratio")])
def test_load_project_refuses_a_choice_the_core_does_not_offer(scratch, key, value):
    path = scratch / "edited.wwi"
    path.write_text(json.dumps({"format": 1, "before": "b", key: value}))
    with pytest.raises(WaterwayError) as err:
        load_project(path)
    assert "edited.wwi" in str(err.value) and key in str(err.value) and value in str(err.value)
