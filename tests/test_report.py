"""PDF report: opens, expected pages, text carries the figures of changes.csv."""

import csv

import pytest
from pypdf import PdfReader

from waterway_gui.core.actions import rethreshold
from waterway_gui.core.deliver.report import build_report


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
    assert any("STSong" in f for f in fonts)
