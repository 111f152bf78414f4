"""The Chinese report's font and line breaking.

Chinese text is set in WenQuanYi Micro Hei (``resources/fonts``, Apache-2.0), embedded in the PDF:
it holds the Han characters and, from Droid Sans, proportional Latin letters, so a Latin run in a
Chinese sentence ("EPSG:32649", "Otsu") is spaced by the glyphs it is drawn with, on any viewer.

Lines of Chinese paragraphs break between any two characters except inside a Latin word, before
punctuation that may not start a line and after punctuation that may not end one (the kinsoku
rule); reportlab's own CJK wrap lacks most full-width punctuation (a "，" could start a line).
"""

from __future__ import annotations

from importlib import resources

from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.ttfonts import TTFont
from reportlab.platypus import Paragraph
from reportlab.platypus.paragraph import ParaLines, cjkU, makeCJKParaLine
from reportlab.rl_config import _FUZZ

ZH_FACE = "WenQuanYiMicroHei"
FONT_FILE = "wqy-microhei.ttc"

# Closing brackets and quotes, stops, commas, colons, iteration and prolonged-sound marks, small kana.
NO_LINE_START = frozenset(
    "，。、：；！？）》」』】〕〉］｝’”…‥・·％‰℃°′″々ー〜"
    "!),.:;?]}%"
    "ぁぃぅぇぉっゃゅょゎァィゥェォッャュョヮヵヶ")
# Opening brackets and quotes, currency signs.
NO_LINE_END = frozenset("（《「『【〔〈［｛‘“([{$£¥￥#")


def font_path() -> str:
    """The path of the font file shipped with the package."""
    return str(resources.files("waterway_gui") / "resources" / "fonts" / FONT_FILE)


def register_zh_font() -> str:
    """Register the Chinese report's font with reportlab (once) and return its face name."""
    if ZH_FACE not in pdfmetrics.getRegisteredFontNames():
        pdfmetrics.registerFont(TTFont(ZH_FACE, font_path(), subfontIndex=0))
        # No bold face exists: <b> keeps the regular glyphs rather than failing.
        pdfmetrics.registerFontFamily(ZH_FACE, normal=ZH_FACE, bold=ZH_FACE, italic=ZH_FACE, boldItalic=ZH_FACE)
    return ZH_FACE


def _is_cjk(ch: str) -> bool:
    o = ord(ch)
    return 0x2E80 <= o <= 0x9FFF or 0xF900 <= o <= 0xFAFF or 0xFF00 <= o <= 0xFFEF or 0x20000 <= o


def may_break_before(prev: str, ch: str) -> bool:
    """Whether a line may end after ``prev`` and the next begin with ``ch``."""
    if ch in NO_LINE_START or prev in NO_LINE_END or ch.isspace() or not ch or not prev:
        return False
    # Inside a run of Latin letters and figures only at a space (a word stays whole).
    return prev.isspace() or _is_cjk(prev) or _is_cjk(ch)


def break_lines(units: list, max_widths: list[float], calc_bounds: bool) -> ParaLines:
    """Greedy line breaking of ``units`` (reportlab's per-character ``cjkU``) at the breaks
    :func:`may_break_before` allows; a line with no allowed break is cut where it is full."""
    lines: list = []
    start, n = 0, len(units)
    while start < n:
        max_w = max_widths[min(len(lines), len(max_widths) - 1)]
        used, last_ok, i, end, hard = 0.0, None, start, n, False
        while i < n:
            u = units[i]
            if i > start and may_break_before(units[i - 1], u):
                last_ok = i
            if hasattr(u.frag, "lineBreak"):
                end, hard = i + 1, True
                break
            if used + u.width > max_w + _FUZZ and i > start:
                end = last_ok if last_ok is not None else i
                # No allowed break on a full line: cut here, the marks that may not start a line hanging.
                while end < n and units[end] in NO_LINE_START:
                    end += 1
                break
            used += u.width
            i += 1
        seg = units[start:end]
        width = sum(u.width for u in seg)
        lines.append(makeCJKParaLine(seg, max_w, width, max_w - width, hard, calc_bounds))
        start = end
    return ParaLines(kind=1, lines=lines)


class KinsokuParagraph(Paragraph):
    """A reportlab Paragraph whose CJK wrap (``wordWrap="CJK"``) follows :func:`break_lines`;
    with any other wrap it is reportlab's Paragraph."""

    def breakLinesCJK(self, maxWidths):  # noqa: N802, N803 - reportlab's names
        if not isinstance(maxWidths, (list, tuple)):
            maxWidths = [maxWidths]
        if not self.frags or self.bulletText or getattr(self.style, "endDots", None):
            return super().breakLinesCJK(maxWidths)
        if hasattr(self, "blPara") and getattr(self, "_splitpara", 0):
            return self.blPara
        self.height = 0
        units = []
        for f in self.frags:
            text = f.text.decode("utf8") if isinstance(f.text, bytes) else f.text
            units.extend([cjkU(t, f, "utf8") for t in text] if text else [cjkU(text, f, "utf8")])
        auto = getattr(self, "autoLeading", getattr(self.style, "autoLeading", ""))
        return break_lines(units, list(maxWidths), auto not in ("", "off"))
