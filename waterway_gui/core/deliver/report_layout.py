"""Page layout shared by the PDF reports: the A4 page and margins, paragraph styles, tables,
number formatting, the title-block texts (reach name, CRS) and the PDF writer with its footer.

Kept apart from the change report (``report``) and the survey report (``report_survey``) so both
use it without importing each other.
"""

from __future__ import annotations

from pathlib import Path

from reportlab import rl_config
from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle, getSampleStyleSheet
from reportlab.lib.units import mm
from reportlab.platypus import SimpleDocTemplate, Table, TableStyle

from ..atomic import atomic_path
from ..errors import WaterwayError

PAGE_W, PAGE_H = A4
MARGIN = 16 * mm


class ReportError(WaterwayError):
    """The report cannot be built from this run folder."""


def _fmt(v, spec=".2f", missing="n/a") -> str:
    return missing if v is None else format(v, spec)


def _styles(font: str | None = None):
    ss = getSampleStyleSheet()
    st = {"h1": ss["Title"], "h2": ss["Heading2"], "body": ss["BodyText"],
          "small": ParagraphStyle("small", parent=ss["BodyText"], fontSize=8, leading=10)}
    if font:
        st = {k: ParagraphStyle(f"{k}_{font}", parent=v, fontName=font, wordWrap="CJK") for k, v in st.items()}
    return st


def _table(rows, widths, header=True, font=7.5, face: str | None = None, compact: bool = False) -> Table:
    """A grid table (first row a header unless ``header`` is false); ``compact``: rows one
    point apart from their text, for long lists."""
    t = Table(rows, colWidths=widths, repeatRows=1 if header else 0)
    st = [("FONTSIZE", (0, 0), (-1, -1), font), ("GRID", (0, 0), (-1, -1), 0.25, colors.grey),
          ("VALIGN", (0, 0), (-1, -1), "MIDDLE")]
    if compact:
        st += [("TOPPADDING", (0, 0), (-1, -1), 1), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
               ("LEADING", (0, 0), (-1, -1), font + 1.5)]
    if face:
        st.append(("FONTNAME", (0, 0), (-1, -1), face))
    if header:
        st += [("BACKGROUND", (0, 0), (-1, 0), colors.Color(0.88, 0.9, 0.94)),
               ("FONTNAME", (0, 0), (-1, 0), face or "Helvetica-Bold")]
    t.setStyle(TableStyle(st))
    return t


def _reach_name(run_dir: Path, params: dict, title: str | None) -> str:
    """The reach the report is about: the title given, the run's title, else the survey's folder."""
    return title or params.get("title") or f"Reach {Path(params.get('before', run_dir)).parent.name}"


def _write_pdf(out: Path, story: list, footer_text: str, title: str, T, face: str | None) -> None:
    """Lay out ``story`` on A4 with the footer (report name, page number), atomically."""
    def footer(canv, doc):
        canv.setFont(face or "Helvetica", 7)
        canv.drawString(MARGIN, 9 * mm, footer_text)
        canv.drawRightString(PAGE_W - MARGIN, 9 * mm, T("page {0}").format(doc.page))

    saved = rl_config.useA85
    # Binary streams: reportlab's default ASCII85 text encoding makes every image a quarter larger.
    rl_config.useA85 = 0
    try:
        with atomic_path(out) as tmp:
            doc = SimpleDocTemplate(str(tmp), pagesize=A4, leftMargin=MARGIN, rightMargin=MARGIN,
                                    topMargin=MARGIN, bottomMargin=MARGIN, title=title, author="Waterway Inspector")
            doc.build(story, onFirstPage=footer, onLaterPages=footer)
    finally:
        rl_config.useA85 = saved


def _crs_text(run: dict, T) -> str:
    """The CRS line: the output CRS, and the projected CRS the run was computed in if different."""
    from pyproj import CRS

    work, out = run.get("crs_epsg"), run.get("output_crs_epsg") or run.get("crs_epsg")
    try:
        name = CRS.from_epsg(int(out)).name
    except Exception:  # noqa: BLE001 - a name is a nicety
        name = ""
    text = f"EPSG:{out}" + (f" ({name})" if name else "")
    if work and out and int(work) != int(out):
        text += T("; computed in EPSG:{0}, deliverables *_epsg{1}.tif").format(work, out)
    return text
