"""PDF report: opens, expected pages, text carries the figures of changes.csv."""

import csv

import pytest
from pypdf import PdfReader

from waterway_gui.core.actions import rethreshold
from waterway_gui.core.deliver.report import REPORT_MIN_AREA_M2, build_report


@pytest.fixture(scope="module")
def run_dir(pair_run):
    """The shared run of the small pair (read only: tests that change it work on a copy)."""
    return pair_run


def test_report_text_matches_changes_csv(run_dir):
    path = run_dir / "report.pdf"
    assert path.exists()
    reader = PdfReader(str(path))
    text = "\n".join(p.extract_text() for p in reader.pages)
    rows = list(csv.DictReader(open(run_dir / "changes.csv")))
    assert len(reader.pages) >= 4
    assert f"{len(rows)} changed regions" in text
    for r in rows:
        if float(r["area_m2"]) >= REPORT_MIN_AREA_M2:     # the smaller ones are counted, not listed
            assert r["area_m2"] in text
    assert "Test reach" in text and "EPSG:32649" in text and "Limitations" in text


def test_report_without_changes_says_so(run_dir, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    res = rethreshold(copy, 255.0)
    assert res.regions == []
    out = build_report(copy, copy / "none.pdf")
    text = "\n".join(p.extract_text() for p in PdfReader(str(out)).pages)
    assert "No change was detected" in text


def test_chinese_report_text(run_dir, tmp_path):
    rows = list(csv.DictReader(open(run_dir / "changes.csv")))
    out = build_report(run_dir, tmp_path / "zh.pdf", title="嘉鱼河段", lang="zh")
    reader = PdfReader(str(out))
    text = "\n".join(p.extract_text() for p in reader.pages)
    assert f"{len(rows)} 个变化区域" in text and "局限性" in text and "嘉鱼河段" in text
    fonts = {str(f.get("/BaseFont")) for p in reader.pages for f in (p["/Resources"].get("/Font") or {}).values()}
    assert any("WenQuanYiMicroHei" in f for f in fonts)


def test_map_read_of_a_window_beyond_the_raster_uses_its_overviews(tmp_path):
    """The report's map read (``report_maps._read``), inside a ``rasterio.Env`` as in the
    pipeline: a window hanging over the raster's top-left corner reads, inside, the numpy 2 x 2
    means of the source (from the COG's first overview), empty and invalid outside."""
    import numpy as np
    import rasterio

    from waterway_gui.core.compute import cache_env
    from waterway_gui.core.deliver.report_maps import _read
    from waterway_gui.core.ortho import cog

    y, x = np.mgrid[0:2048, 0:2048]
    band = (127 + 100 * np.sin(x / 41.0) * np.cos(y / 29.0)).astype(np.uint8)
    rgb = np.stack([band, 255 - band, band // 2])
    t = rasterio.Affine(1.0, 0, 1000.0, 0, -1.0, 5000.0)
    src = tmp_path / "src.tif"
    with rasterio.open(src, "w", driver="GTiff", width=2048, height=2048, count=3, dtype="uint8", crs="EPSG:32650",
                       transform=t, tiled=True, photometric="RGB") as ds:
        ds.write(rgb)
    dom = cog.convert(src, tmp_path / "dom.tif", cog.dom_spec(), scratch=True)
    bounds = (1000.0 - 512, 5000.0 - 2048 + 256, 1000.0 + 1536, 5000.0 + 256)   # 512 px west, 256 north
    with rasterio.Env(**cache_env(64)):
        data, mask, b = _read(dom, bounds, max_px=1024)
    assert data.shape == (3, 1024, 1024) and b == pytest.approx(bounds)
    ref = rgb[:, :1792, :1536].reshape(3, 896, 2, 768, 2).astype(float).mean(axis=(2, 4))
    assert np.abs(data[:, 128:, 256:] - ref).max() <= 1.0
    assert mask[128:, 256:].all() and not mask[:128].any() and not mask[:, :256].any()
    assert not data[:, :128].any() and not data[:, :, :256].any()
