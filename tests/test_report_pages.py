"""The change report as it is sent (issue 41, "a report worth sending"): its size and images,
the regions numbered on the overview and outlined in the atlas, the reporting minimum area, and
the Chinese report rendered by poppler: Latin words as wide as the embedded font draws them, no
line starting with punctuation."""

from __future__ import annotations

import csv
import html
import re
import shutil
import subprocess

import numpy as np
import pytest
from pypdf import PdfReader

from waterway_gui.core.deliver.report import REPORT_MIN_AREA_M2, build_report
from waterway_gui.core.deliver.report_fonts import (
    NO_LINE_START,
    ZH_FACE,
    KinsokuParagraph,
    font_path,
    register_zh_font,
)
from waterway_gui.core.deliver.report_maps import PRINT_DPI

poppler = pytest.mark.skipif(shutil.which("pdftoppm") is None or shutil.which("pdftotext") is None,
                             reason="poppler-utils not installed")
DPI = 300
FULL_WIDTH_NO_START = {c for c in NO_LINE_START if ord(c) >= 0x2000}


@pytest.fixture(scope="module")
def reports(pair_run, tmp_path_factory):
    """The English and the Chinese change report of the shared small run, and its regions."""
    tmp = tmp_path_factory.mktemp("pages")
    rows = list(csv.DictReader(open(pair_run / "changes.csv")))
    return (build_report(pair_run, tmp / "en.pdf"), build_report(pair_run, tmp / "zh.pdf", lang="zh"), rows)


def _words(pdf, page: int) -> list[tuple[str, float, float, float, float]]:
    """The words of a page with their boxes (points), as ``pdftotext -bbox`` gives them."""
    out = subprocess.run(["pdftotext", "-bbox", "-f", str(page), "-l", str(page), str(pdf), "-"],
                         capture_output=True, text=True, check=True).stdout
    return [(html.unescape(m[5]), float(m[1]), float(m[2]), float(m[3]), float(m[4])) for m in re.finditer(
        r'<word xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">([^<]*)</word>', out)]


def _ink_span(mask: np.ndarray) -> int:
    cols = np.flatnonzero(mask.any(axis=0))
    return int(cols[-1] - cols[0] + 1) if cols.size else 0


def _page_ink(pdf, page: int, tmp_path) -> np.ndarray:
    """The page rendered by ``pdftoppm`` at :data:`DPI`, dark pixels true."""
    from PIL import Image

    stem = tmp_path / f"page{page}"
    subprocess.run(["pdftoppm", "-r", str(DPI), "-gray", "-f", str(page), "-l", str(page), "-singlefile",
                    str(pdf), str(stem)], check=True)
    return np.asarray(Image.open(f"{stem}.pgm")) < 128


def _font_ink(word: str, size_pt: float) -> int:
    """The ink width (pixels at :data:`DPI`) of ``word`` drawn by FreeType from the shipped font."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.truetype(font_path(), index=0, size=round(size_pt * DPI / 72))
    im = Image.new("L", (4000, 300), 255)
    ImageDraw.Draw(im).text((20, 80), word, font=font, fill=0)
    return _ink_span(np.asarray(im) < 128)


def test_chinese_report_embeds_one_font_for_both_scripts(reports):
    """Every text font of the Chinese report is the shipped font, embedded (a subset), except
    Helvetica of the map's coordinates and scale bar."""
    _, zh, _ = reports
    fonts = {}
    for p in PdfReader(str(zh)).pages:
        for f in (p["/Resources"].get("/Font") or {}).values():
            f = f.get_object()
            fonts[str(f["/BaseFont"])] = f
    ours = {name: f for name, f in fonts.items() if ZH_FACE in name}
    assert ours and all("/FontFile2" in f["/FontDescriptor"] for f in ours.values())
    assert {n for n in fonts if n not in ours} <= {"/Helvetica", "/Helvetica-Bold"}


@poppler
def test_latin_words_of_the_chinese_report_are_as_wide_as_their_font_draws_them(reports, tmp_path):
    """Rendered by poppler, each Latin word of the Chinese report's first page is as wide as
    FreeType draws it in the shipped font at the size of its box (within 3 %, or 2 px at 300 dpi). The CID font
    STSong-Light of the previous version, which poppler replaces by another font at STSong's
    advance widths, failed this by 5-12 % (Latin letters squeezed together)."""
    _, zh, _ = reports
    ink = _page_ink(zh, 1, tmp_path)
    s = DPI / 72
    checked = []
    for word, x0, y0, x1, y1 in _words(zh, 1):
        size = round((y1 - y0) * 2) / 2          # the box is the font's ascent to descent: 1.005 em
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9:.\-/()]{3,}", word) or size < 7:
            continue                             # the maps' 6 pt Helvetica is not the report's font
        got = _ink_span(ink[int(y0 * s):int(y1 * s) + 1, int(x0 * s) - 6:int(x1 * s) + 6])
        want = _font_ink(word, size)
        checked.append(word)
        assert abs(got - want) <= max(2, 0.03 * want), (word, size, got, want)
    assert {"waterway-inspector", "EPSG:32649"} <= set(checked), checked


def test_no_line_of_a_chinese_paragraph_starts_with_punctuation():
    """At every width from 3 to 40 characters, the lines of a paragraph mixing Chinese, Latin
    and punctuation join to its text, never start with a mark that may not start a line, and
    never cut a Latin word that fits on a line."""
    from reportlab.lib.styles import ParagraphStyle

    style = ParagraphStyle("zh", fontName=register_zh_font(), fontSize=10, leading=13, wordWrap="CJK")
    text = ("检查点：每对影像留出一部分连接点不参与优化，并在优化后的 POS 下重新匹配；解算从未使用它们。"
            "坐标单位为米，EPSG:32649。<b>透明</b>：低于阈值（Otsu）；白色：覆盖范围以外！“引号”、《书名》……完")
    plain = re.sub(r"</?b>", "", text)
    for width in range(30, 400):
        p = KinsokuParagraph(text, style)
        p.wrap(width, 10000)
        lines = ["".join(w.text for w in line.words) for line in p.blPara.lines]
        assert "".join(lines) == plain, width
        assert not [ln for ln in lines[1:] if ln[:1] in NO_LINE_START], (width, lines)
        if width >= 60:
            assert all(("EPSG" in ln) == ("32649" in ln) for ln in lines), (width, lines)


@poppler
def test_no_line_of_the_chinese_report_starts_with_punctuation(reports):
    """The lines poppler finds on every page of the Chinese report."""
    _, zh, _ = reports
    out = subprocess.run(["pdftotext", "-bbox-layout", str(zh), "-"], capture_output=True, text=True,
                         check=True).stdout
    lines = [html.unescape(" ".join(re.findall(r"<word[^>]*>([^<]*)</word>", m)))
             for m in re.findall(r"<line[^>]*>(.*?)</line>", out, flags=re.S)]
    assert len(lines) > 50
    assert not [ln for ln in lines if ln[:1] in FULL_WIDTH_NO_START]


def test_report_fits_in_an_email_with_jpeg_maps_at_print_resolution(reports, pair_run):
    """Both reports are under 2 MB (the version before them: 10.4 MB for this run), every map
    image a JPEG of about PRINT_DPI on the page at most, the overview on the first page."""
    en, zh, _ = reports
    for pdf in (en, zh):
        assert pdf.stat().st_size < 2_000_000, pdf.stat().st_size
        reader = PdfReader(str(pdf))
        images = [(k, img) for k, p in enumerate(reader.pages)
                  for img in (p["/Resources"].get("/XObject") or {}).values()
                  if img.get_object()["/Subtype"] == "/Image"]
        assert images and {k for k, _ in images} >= {0}
        filters = [img.get_object()["/Filter"] for _, img in images]
        assert all([str(f) for f in (x if isinstance(x, list) else [x])] == ["/DCTDecode"] for x in filters), filters
    if shutil.which("pdfimages"):
        out = subprocess.run(["pdfimages", "-list", str(en)], capture_output=True, text=True, check=True).stdout
        ppi = [float(line.split()[12]) for line in out.splitlines()[2:]]
        # The first page's overview may be shrunk a little to fit the page after its image was made.
        assert ppi and max(ppi) <= PRINT_DPI * 1.15, ppi


def _labels(pdf, page: int) -> set[str]:
    """The region numbers drawn on a page's maps (6.5 pt bold text in white boxes)."""
    data = PdfReader(str(pdf)).pages[page].get_contents().get_data().decode("latin-1")
    return set(re.findall(r"6\.5 Tf[^()]*?\((\d+)\) Tj", data))


def test_regions_below_the_reporting_minimum_are_counted_not_listed(pair_run, tmp_path):
    """With the minimum between two region areas: the smaller regions are named in one sentence
    (count and total area), absent from the table, the map numbers and the atlas; the listed
    ones are in the table, the most significant numbered on the overview and outlined on its
    atlas page."""
    rows = list(csv.DictReader(open(pair_run / "changes.csv")))
    areas = sorted(float(r["area_m2"]) for r in rows)
    assert len(areas) >= 4
    limit = (areas[2] + areas[3]) / 2
    small = [r for r in rows if float(r["area_m2"]) < limit]
    out = build_report(pair_run, tmp_path / "r.pdf", min_report_area_m2=limit)
    reader = PdfReader(str(out))
    pages = [" ".join(p.extract_text().split()) for p in reader.pages]
    total = sum(float(r["area_m2"]) for r in small)
    note = f"{len(small)} regions below {limit:g} m² not listed, total {total:.2f} m²."
    assert note in pages[0] and note in " ".join(pages[1:])
    table = next(p for p in pages if "Statistics and changed regions" in p)
    listed = set(re.findall(r"(?:^| )(\d+) [\d.]+ [\d.]+ \d{5,}\.\d\d \d{6,}\.\d\d", table))
    assert listed == {r["id"] for r in rows} - {r["id"] for r in small}
    numbers = _labels(out, 0)
    assert rows[0]["id"] in numbers and numbers <= listed
    atlas = [(k, m[1]) for k, p in enumerate(pages) if (m := re.search(r"Atlas: region (\d+)", p))]
    assert [i for _, i in atlas] == [r["id"] for r in rows if r not in small][:6]
    first = reader.pages[atlas[0][0]].get_contents().get_data().decode("latin-1")
    assert "0 .35 1 RG" in first and "1.4 w" in first      # the region outlined, heavier
    assert f"Reporting minimum area {limit:g} m²" in " ".join(pages)


def test_default_reporting_minimum_is_stated(reports):
    en, _, rows = reports
    text = " ".join(" ".join(p.extract_text().split()) for p in PdfReader(str(en)).pages)
    assert f"Reporting minimum area {REPORT_MIN_AREA_M2:g} m²" in text
    small = [r for r in rows if float(r["area_m2"]) < REPORT_MIN_AREA_M2]
    if small:
        assert f"{len(small)} regions below {REPORT_MIN_AREA_M2:g} m² not listed" in text
    else:
        assert "not listed" not in text
