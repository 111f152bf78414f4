"""PDF change report, built section by section with reportlab (no display, no Qt).

Sections: title block, overview map, before/after/change thumbnails, method and parameters,
accuracy, statistics, region table, atlas pages of the largest regions, limitations.
Maps are raster images with vector overlays (frame, coordinate ticks, scale bar, north arrow,
legend, EPSG) drawn by reportlab, so text stays text.
"""

from __future__ import annotations

import csv
import datetime as dt
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from PIL import Image
from rasterio.enums import Resampling
from reportlab.graphics.charts.barcharts import VerticalBarChart
from reportlab.graphics.shapes import Drawing, String
from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle, getSampleStyleSheet
from reportlab.lib.units import mm
from reportlab.platypus import (
    Flowable,
    KeepTogether,
    PageBreak,
    Paragraph,
    SimpleDocTemplate,
    Spacer,
    Table,
    TableStyle,
)

from ..atomic import atomic_path
from ..change import colour_lut
from ..errors import WaterwayError
from ..progress import Progress
from ..runfolder import RunFolder

PAGE_W, PAGE_H = A4
MARGIN = 16 * mm


class ReportError(WaterwayError):
    """The report cannot be built from this run folder."""


@dataclass
class MapImage:
    """An RGB image covering a world rectangle (row 0 = north)."""

    rgb: np.ndarray
    bounds: tuple[float, float, float, float]


def _read(path: Path, bounds=None, max_px: int = 1400, resampling=Resampling.average):
    with rasterio.open(path) as ds:
        win = (rasterio.windows.Window(0, 0, ds.width, ds.height) if bounds is None else
               rasterio.windows.from_bounds(*bounds, transform=ds.transform).round_offsets().round_lengths())
        scale = max(win.width / max_px, win.height / max_px, 1.0)
        h, w = max(int(win.height / scale), 1), max(int(win.width / scale), 1)
        data = ds.read(window=win, out_shape=(ds.count, h, w), resampling=resampling, boundless=True)
        mask = ds.read_masks(1, window=win, out_shape=(h, w), boundless=True) > 0
        b = rasterio.windows.bounds(win, ds.transform)
    return data, mask, (b[0], b[1], b[2], b[3])


def render_map(run_dir: Path, layer: str, bounds=None, max_px: int = 1400, alpha: float = 0.85) -> MapImage:
    """``before``, ``after`` or ``change`` (after DOM with the coloured change overlay)."""
    names = RunFolder(run_dir)
    dom = names.display_dom("before" if layer == "before" else "after")
    data, mask, b = _read(dom, bounds, max_px)
    rgb = np.moveaxis(data[:3], 0, 2).astype(np.float32)
    rgb[~mask] = 255.0
    if layer == "change":
        col, cmask, _ = _read(names.change_color, b, max_px, Resampling.nearest)
        col = np.asarray(Image.fromarray(np.moveaxis(col, 0, 2)).resize((rgb.shape[1], rgb.shape[0]), Image.NEAREST))
        a = (col[..., 3:4] / 255.0) * alpha
        rgb = rgb * (1 - a) + col[..., :3] * a
    return MapImage(np.clip(rgb, 0, 255).astype(np.uint8), b)


def _nice(x: float) -> float:
    e = 10 ** np.floor(np.log10(x))
    for m in (1, 2, 5, 10):
        if m * e >= x:
            return float(m * e)
    return float(10 * e)


class MapFlowable(Flowable):
    """A map image with a frame, coordinate ticks, scale bar and north arrow in vector."""

    def __init__(self, img: MapImage, width: float, epsg: int | None = None, ticks: bool = True,
                 title: str | None = None, max_height: float | None = None, font: str | None = None) -> None:
        super().__init__()
        self.font = font
        self.img = img
        h, w = img.rgb.shape[:2]
        if max_height is not None and width * h / w > max_height:
            width = max_height * w / h
        self.width = width
        self.height = width * h / w
        self.epsg, self.ticks, self.title = epsg, ticks, title
        self.pad = 9 * mm if ticks else 0

    def wrap(self, aw, ah):
        return self.width + self.pad, self.height + self.pad + (4 * mm if self.title else 0)

    def draw(self) -> None:
        c = self.canv
        x0, y0 = self.pad, self.pad
        buf = io.BytesIO()
        Image.fromarray(self.img.rgb).save(buf, "PNG")
        buf.seek(0)
        from reportlab.lib.utils import ImageReader

        c.drawImage(ImageReader(buf), x0, y0, self.width, self.height)
        c.setStrokeColor(colors.black)
        c.setLineWidth(0.6)
        c.rect(x0, y0, self.width, self.height)
        xmin, ymin, xmax, ymax = self.img.bounds
        sx = self.width / (xmax - xmin)
        if self.title:
            c.setFont(self.font or "Helvetica-Bold", 8)
            c.drawString(x0, y0 + self.height + 1.5 * mm, self.title)
        if self.ticks:
            c.setFont("Helvetica", 6)
            step = _nice((xmax - xmin) / 4)
            for e in np.arange(np.ceil(xmin / step) * step, xmax, step):
                x = x0 + (e - xmin) * sx
                c.line(x, y0, x, y0 - 1.5 * mm)
                c.drawCentredString(x, y0 - 4 * mm, f"{e:.0f}")
            for n in np.arange(np.ceil(ymin / step) * step, ymax, step):
                y = y0 + (n - ymin) * sx
                c.line(x0, y, x0 - 1.5 * mm, y)
                c.saveState()
                c.translate(x0 - 2.5 * mm, y)
                c.rotate(90)
                c.drawCentredString(0, 0, f"{n:.0f}")
                c.restoreState()
        # Scale bar: a round length near a fifth of the width.
        length = _nice((xmax - xmin) / 5)
        bar = length * sx
        bx, by = x0 + 3 * mm, y0 + 3 * mm
        c.setFillColor(colors.white)
        c.rect(bx - 1.5 * mm, by - 1.5 * mm, bar + 3 * mm, 6 * mm, stroke=0, fill=1)
        c.setFillColor(colors.black)
        c.rect(bx, by, bar / 2, 1.2 * mm, stroke=1, fill=1)
        c.rect(bx + bar / 2, by, bar / 2, 1.2 * mm, stroke=1, fill=0)
        c.setFont("Helvetica", 6)
        c.drawString(bx, by + 2 * mm, f"0        {length:g} m")
        # North arrow (the grid is north-up).
        ax, ay = x0 + self.width - 7 * mm, y0 + self.height - 11 * mm
        c.setFillColor(colors.white)
        c.circle(ax, ay + 3 * mm, 4.5 * mm, stroke=0, fill=1)
        c.setFillColor(colors.black)
        p = c.beginPath()
        p.moveTo(ax, ay + 6.5 * mm)
        p.lineTo(ax - 2 * mm, ay)
        p.lineTo(ax, ay + 1.2 * mm)
        p.lineTo(ax + 2 * mm, ay)
        p.close()
        c.drawPath(p, stroke=0, fill=1)
        c.setFont("Helvetica-Bold", 6)
        c.drawCentredString(ax, ay - 2.5 * mm, "N")
        if self.epsg:
            c.setFont("Helvetica", 6)
            c.drawRightString(x0 + self.width - 1 * mm, y0 + 1.2 * mm, f"EPSG:{self.epsg}")


def _legend(bounds: list[float], T=lambda t: t, font: str = "Helvetica") -> Table:
    lut = colour_lut(bounds)
    cells, styles = [], []
    for k, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        c = lut[min(int((lo + hi) / 2), 255)]
        cells.append(["", f"D {lo:.1f} – {hi:.1f}" + (T(" and above") if k == len(bounds) - 2 else "")])
        styles.append(("BACKGROUND", (0, k), (0, k), colors.Color(c[0] / 255, c[1] / 255, c[2] / 255)))
    t = Table(cells, colWidths=[6 * mm, 52 * mm], rowHeights=4.5 * mm)
    t.setStyle(TableStyle(styles + [("FONTSIZE", (0, 0), (-1, -1), 7), ("FONTNAME", (0, 0), (-1, -1), font),
                                    ("BOX", (0, 0), (0, -1), 0.3, colors.grey)]))
    return t


def _residual_chart(run_dir: Path, width: float, T=lambda t: t, font: str = "Helvetica") -> Drawing | None:
    """EKF innovation per exposure of both epochs, side by side in one drawing (one line of the page)."""
    series = []
    for name in ("before", "after"):
        path = run_dir / f"{name}_ekf.csv"
        if path.exists():
            with open(path, newline="") as fh:
                vals = [float(r["innovation_px"]) if r["innovation_px"] not in ("", "nan") else 0.0
                        for r in csv.DictReader(fh)]
            if vals:
                series.append((name, vals))
    if not series:
        return None
    d = Drawing(width, 32 * mm)
    part = width / len(series)
    for k, (name, vals) in enumerate(series):
        ch = VerticalBarChart()
        ch.x, ch.y, ch.width, ch.height = k * part + 10 * mm, 6 * mm, part - 14 * mm, 22 * mm
        ch.data = [vals]
        ch.bars[0].fillColor = colors.Color(0.35, 0.6, 0.85)
        ch.categoryAxis.visibleLabels = False
        ch.valueAxis.valueMin = 0
        ch.valueAxis.labels.fontSize = 6
        d.add(ch)
        d.add(String(k * part + 10 * mm, 29 * mm,
                     T("{0}: EKF innovation per exposure (px, before the update)").format(T(name)),
                     fontSize=7, fontName=font))
    return d


def _geometry_warnings(f: dict, S, T) -> list:
    """Paragraphs naming the frames the check points contradict or cannot verify, and the
    frames the POS check left as recorded on weak evidence (suspects)."""
    out = []
    for e in ("before", "after"):
        c = f.get(f"{e}_seam_check") or {}
        named = [(T("disagree with their neighbours at the check points (the map may be wrong there)"), c.get("flagged")),
                 (T("share no check point with any neighbour they overlap (not verified)"), c.get("unverified")),
                 (T("suspect POS left as recorded (weak or ambiguous image evidence)"),
                  [r["image"] for r in f.get(f"{e}_repairs", []) if r.get("kind") == "suspect"])]
        for text, names in named:
            if names:
                out.append(Paragraph(f"<b>{T(e)}</b>: " + T("{0} frame(s) {1}: {2}").format(
                    len(names), text, ", ".join(names[:12]) + (" …" if len(names) > 12 else "")), S["small"]))
    return out


def _fmt(v, spec=".2f", missing="n/a") -> str:
    return missing if v is None else format(v, spec)


def _styles(font: str | None = None):
    ss = getSampleStyleSheet()
    st = {"h1": ss["Title"], "h2": ss["Heading2"], "body": ss["BodyText"],
          "small": ParagraphStyle("small", parent=ss["BodyText"], fontSize=8, leading=10)}
    if font:
        st = {k: ParagraphStyle(f"{k}_{font}", parent=v, fontName=font, wordWrap="CJK") for k, v in st.items()}
    return st


def _table(rows, widths, header=True, font=7.5, face: str | None = None) -> Table:
    t = Table(rows, colWidths=widths, repeatRows=1 if header else 0)
    st = [("FONTSIZE", (0, 0), (-1, -1), font), ("GRID", (0, 0), (-1, -1), 0.25, colors.grey),
          ("VALIGN", (0, 0), (-1, -1), "MIDDLE")]
    if face:
        st.append(("FONTNAME", (0, 0), (-1, -1), face))
    if header:
        st += [("BACKGROUND", (0, 0), (-1, 0), colors.Color(0.88, 0.9, 0.94)),
               ("FONTNAME", (0, 0), (-1, 0), face or "Helvetica-Bold")]
    t.setStyle(TableStyle(st))
    return t


METHOD_TEXT = {
    "irmad": "IR-MAD (iteratively reweighted multivariate alteration detection, Nielsen 2007): canonical "
             "correlation of the two epochs' bands, insensitive to a change of brightness, contrast or colour balance",
    "difference": "multi-band difference D = sqrt(Σ w_i ΔI_i²) (the paper's eqs. 9-11)",
}
UNIT_TEXT = {
    "irmad": "10·sqrt(Z), Z = Σ (MAD_i/σ_i)² chi-square distributed on unchanged ground (tenths of a standard "
             "deviation)",
    "difference": "digital numbers (0-255) of the weighted band difference",
}


def _radiometry_text(method: str, change: dict, f: dict, T) -> str:
    if method == "irmad":
        rho = (f.get("irmad") or {}).get("rho")
        return T("by the IR-MAD fit itself") + (f" (ρ = {', '.join(f'{r:.3f}' for r in rho)})" if rho else "")
    return T("on") if change.get("normalize", True) else T("off (paper's plain variant)")


def load_regions_csv(run_dir: Path) -> list[dict[str, str]]:
    """The region list of ``changes.csv``, most significant first (larger first in older runs)."""
    path = RunFolder(run_dir).changes_csv
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    key = "significance" if rows and "significance" in rows[0] else "area_m2"
    return sorted(rows, key=lambda r: -float(r[key] or 0))


def build_report(run_dir: str | Path, out: str | Path | None = None, title: str | None = None,
                 operator: str | None = None, max_regions: int = 6, max_table_rows: int = 60,
                 progress: Progress | None = None, lang: str = "en", review: str | Path | None = None,
                 include_false_alarms: bool = False) -> Path:
    """Write the PDF change report of a run folder (English, or Chinese with ``lang="zh"``)."""
    from ... import __version__
    from .report_i18n import translator

    T = translator(lang)
    face = None
    if lang == "zh":
        from reportlab.pdfbase import pdfmetrics
        from reportlab.pdfbase.cidfonts import UnicodeCIDFont

        face = "STSong-Light"
        pdfmetrics.registerFont(UnicodeCIDFont(face))

    run_dir = Path(run_dir)
    progress = progress or Progress()
    out = Path(out) if out else run_dir / "report.pdf"
    names = RunFolder(run_dir)
    try:
        run = json.loads(names.run_json.read_text())
    except (OSError, ValueError) as exc:
        raise ReportError(f"no readable run.json ({exc})", run_dir) from exc
    f = run.get("figures", {})
    params = run.get("parameters", {})
    if isinstance(params, dict) and "after" in params and not params["after"]:
        return _survey_report(run_dir, run, out, title, operator, progress, T, face)
    for need in (names.dom("after"), names.dom("before"), names.change_color):
        if not need.exists():
            raise ReportError(f"missing {need.name}: run the pipeline first", run_dir)
    change = params.get("change", {})
    epsg = run.get("crs_epsg")
    S = _styles(face)
    regions = load_regions_csv(run_dir)
    review_note = None
    if review is not None or names.review_json.exists():
        regions, review_note = _apply_review(run_dir, review or names.review_json,
                                             include_false_alarms, T)
    story = []
    reach = _reach_name(run_dir, params, title)
    progress.update(0.05, "title")
    story += [Paragraph(T("Change report: {0}").format(reach), S["h1"])]
    tb = [[T("Before survey"), str(f.get("before_start", "n/a"))[:19], T("After survey"), str(f.get("after_start", "n/a"))[:19]],
          [T("Operator"), operator or "—", T("Report date"), dt.date.today().isoformat()],
          [T("Software"), run.get("software", f"waterway-inspector {__version__}"), T("CRS"), _crs_text(run, T)]]
    story += [_table(tb, [28 * mm, 58 * mm, 28 * mm, 58 * mm], header=False, font=8, face=face), Spacer(1, 4 * mm)]
    n_reg = int(f.get("regions", len(regions)))
    area = float(f.get("changed_area_m2", sum(float(r["area_m2"]) for r in regions)))
    cover = float(f.get("common_area_m2") or 0.0)
    summary = (T("<b>{0} changed regions</b>, {1:.2f} m² changed").format(n_reg, area)
               + (T(" ({0:.2f} % of the {1:.0f} m² common coverage).").format(100 * area / cover, cover) if cover else ".")
               if n_reg else T("<b>No change was detected</b> above the threshold in the common coverage."))
    story += [Paragraph(summary, S["body"]), Spacer(1, 3 * mm)]
    if review_note:
        story += [Paragraph(review_note, S["body"]), Spacer(1, 2 * mm)]
    progress.update(0.15, "overview map")
    overview = render_map(run_dir, "change", max_px=1600)
    bounds = f.get("class_bounds")
    ov = MapFlowable(overview, PAGE_W - 2 * MARGIN - 70 * mm, epsg, title=T("Overview: after DOM with the change classes"), font=face,
                     max_height=PAGE_H - 2 * MARGIN - 75 * mm)
    side = [Paragraph(f"<b>{T('Legend')}</b>", S["small"]), _legend(bounds, T, face or "Helvetica")] if bounds else []
    side += [Spacer(1, 3 * mm), Paragraph(T("Coordinates in metres, EPSG:{0}. Transparent: below the "
                                            "threshold; white: outside the coverage.").format(epsg), S["small"])]
    story += [Table([[ov, side]], colWidths=[PAGE_W - 2 * MARGIN - 62 * mm, 62 * mm],
                    style=[("VALIGN", (0, 0), (-1, -1), "TOP")])]
    story += [PageBreak(), Paragraph(T("Before, after and change"), S["h2"])]
    progress.update(0.35, "thumbnails")
    thumbs = [MapFlowable(render_map(run_dir, k, max_px=700), (PAGE_W - 2 * MARGIN) / 3 - 4 * mm, None,
                          ticks=False, title=T(k), max_height=95 * mm, font=face) for k in ("before", "after", "change")]
    story += [Table([thumbs], colWidths=[(PAGE_W - 2 * MARGIN) / 3] * 3)]
    story += [Paragraph(T("Method and parameters"), S["h2"])]
    thr_method = f.get("threshold_method", change.get("threshold"))
    P = lambda text: Paragraph(text, S["small"])  # noqa: E731 - wrapped table cells
    method = f.get("change_method", change.get("method", "difference"))
    grow = f.get("grow_threshold")
    thr_text = f"{_fmt(f.get('threshold'))} ({thr_method})" + (
        T("; regions grown down to {0}").format(_fmt(grow)) if grow is not None and grow < (f.get("threshold") or 0) else "")
    rows = [[T("Parameter"), T("Value")],
            [T("POS refinement"), str(params.get("refine", "n/a"))],
            [T("POS accuracy assumed (1σ)"), P(T("GNSS 1.5 m horizontal, 1.0 m vertical, attitude 1.5° (non-RTK defaults; RTK flags override)"))],
            [T("Change method"), P(T(METHOD_TEXT.get(method, method)))],
            [T("Change magnitude D"), P(T(UNIT_TEXT.get(method, "")))],
            [T("Band weights (R, G, B)"), ", ".join(f"{w:g}" for w in change.get("weights", [1, 1, 1]))
             if method == "difference" else T("not used by IR-MAD")],
            [T("Threshold"), P(thr_text)],
            [T("Minimum region area"), f"{change.get('min_area_m2', 'n/a')} " + T("m²")],
            [T("Radiometric normalisation"), P(_radiometry_text(method, change, f, T))],
            [T("Co-registration of the epochs"), T("affine + local shift field") if change.get("coregister", True) else T("off")],
            [T("Ground sampling distance"), f"{_fmt(run.get('gsd'), '.3f')} m"]]
    story += [_table(rows, [55 * mm, PAGE_W - 2 * MARGIN - 55 * mm], face=face)]
    story += [Paragraph(T("Accuracy"), S["h2"])]
    acc = _accuracy_rows(f, ("before", "after"), T)
    acc.append([T("Co-registration residual (px)"), _fmt(f.get("coreg_residual_px")), ""])
    story += [_table(acc, [70 * mm, 50 * mm, 50 * mm], face=face)]
    story += [Paragraph(T(CHECK_TEXT), S["small"])]
    story += _geometry_warnings(f, S, T)
    chart = _residual_chart(run_dir, PAGE_W - 2 * MARGIN, T, face or "Helvetica")
    if chart is not None:
        story += [chart]
    progress.update(0.55, "region table")
    story += [PageBreak(), Paragraph(T("Statistics and changed regions"), S["h2"]), Paragraph(summary, S["body"])]
    if regions and review_note:
        rows = [[T(h) for h in ("id", "class", "sev.", "area m²", "centroid E", "centroid N", "mean D", "comment")]]
        made = {"manual": T("drawn"), "merged": T("merged"), "split": T("split")}
        rows += [[r["id"], T(r.get("class") or "unreviewed") + (f" ({made[r['source']]})" if r.get("source") in made else ""),
                  r.get("severity") or "", _num(r["area_m2"]), _num(r["centroid_e"]), _num(r["centroid_n"]),
                  _num(r["mean_d"]), Paragraph(r.get("comment", ""), S["small"])] for r in regions]
        story += [_table(rows, [10 * mm, 33 * mm, 9 * mm, 18 * mm, 23 * mm, 25 * mm, 14 * mm, 46 * mm], face=face)]
    elif regions:
        rows = [[T(h) for h in ("id", "signif.", "area m²", "centroid E", "centroid N", "lat", "lon", "mean D")]]
        rows += [[r["id"], _num(r.get("significance", "")), r["area_m2"], r["centroid_e"], r["centroid_n"],
                  f"{float(r['lat']):.6f}", f"{float(r['lon']):.6f}", r["mean_d"]] for r in regions[:max_table_rows]]
        story += [_table(rows, [10 * mm, 17 * mm, 18 * mm, 25 * mm, 27 * mm, 22 * mm, 24 * mm, 17 * mm], face=face)]
        if len(regions) > max_table_rows:
            story += [Paragraph(T("The {0} most significant of {1} regions are listed (significance = area × "
                                  "mean D / threshold); {2} more are in changes.csv and changes.geojson in the "
                                  "run folder.").format(max_table_rows, len(regions), len(regions) - max_table_rows),
                                S["small"])]
    else:
        story += [Paragraph(T("No region to list."), S["body"])]
    for k, r in enumerate(regions[:max_regions]):
        progress.update(0.6 + 0.35 * k / max(1, min(max_regions, len(regions))), f"atlas {k + 1}")
        story += _atlas_page(run_dir, r, epsg, S, T, face)
    story += [PageBreak(), Paragraph(T("Limitations"), S["h2"])]
    for text in (
            "Absolute accuracy: without ground control points the position, height (scale) and heading of a "
            "whole flight are only as good as the drone's GNSS; the refinement removes the seams between frames, "
            "and the after epoch is co-registered on the before epoch, but the map as a whole may be offset by "
            "metres from its true position.",
            "Water: the river surface changes with level, turbidity and sun glint; areas that are calm water in "
            "both epochs are left out of the analysis, and changes under water are not seen.",
            "Threshold: the change map depends on the threshold on D, found automatically from the histogram of D "
            "(the Methods table says how); the inspector should confirm each region on the before/after images "
            "before acting on it.",
            "Lighting: moved shadows and seasonal vegetation can be detected as change unless the shadow and "
            "vegetation options are on; IR-MAD takes up a global change of brightness, contrast and colour "
            "balance between the flights, but not a different exposure of each frame."):
        story += [Paragraph("• " + T(text), S["body"])]

    _write_pdf(out, story, T("Waterway Inspector change report — {0}").format(reach), f"Change report {reach}", T, face)
    progress.update(1.0, "report written")
    return out


def _accuracy_rows(f: dict, epochs: tuple[str, ...], T) -> list[list[str]]:
    """Seam errors (raw, refined, at check points) and frame counts, one column per epoch."""
    def pair(key: str, e: str) -> str:
        d = f.get(f"{e}_seam_{key}") or {}
        return f"{_fmt(d.get('median_px'))} / {_fmt(d.get('p95_px'))}"

    rows = [[T("Measure")] + [T(e.capitalize()) for e in epochs]]
    for key, label in (("raw", "Seam error, raw POS (median / p95 px)"),
                       ("refined", "Seam error, refined POS (median / p95 px)"),
                       ("check", "Seam error at check points (median / p95 px)")):
        rows.append([T(label)] + [pair(key, e) for e in epochs])
    rows.append([T("Frames")] + [str(f.get(f"{e}_frames", "n/a")) for e in epochs])
    return rows


CHECK_TEXT = ("Check points: a share of every pair's tie points held out of the refinement, and a "
              "fresh matching pass under the refined POS; the solver never saw them, so a wrong "
              "solution that the fitted ties agree with shows here.")


def _survey_report(run_dir: Path, run: dict, out: Path, title: str | None, operator: str | None,
                   progress: Progress, T, face: str | None) -> Path:
    """The report of a single flight (the baseline survey of a reach): its DOM, how well its
    frames fit together, and what was refined; there is nothing to compare it with yet."""
    from ... import __version__

    names = RunFolder(run_dir)
    if not names.dom("before").exists():
        raise ReportError(f"missing {names.dom('before').name}: run the pipeline first", run_dir)
    f = run.get("figures", {})
    params = run.get("parameters", {})
    epsg = run.get("crs_epsg")
    S = _styles(face)
    reach = _reach_name(run_dir, params, title)
    progress.update(0.05, "title")
    story = [Paragraph(T("Survey report: {0}").format(reach), S["h1"])]
    tb = [[T("Survey"), str(f.get("before_start", "n/a"))[:19], T("Report date"), dt.date.today().isoformat()],
          [T("Operator"), operator or "—", T("CRS"), _crs_text(run, T)],
          [T("Software"), run.get("software", f"waterway-inspector {__version__}"), "", ""]]
    story += [_table(tb, [28 * mm, 58 * mm, 28 * mm, 58 * mm], header=False, font=8, face=face), Spacer(1, 4 * mm)]
    with rasterio.open(names.dom("before")) as ds:
        w_m, h_m = ds.width * ds.res[0], ds.height * ds.res[1]
        size = f"{ds.width} × {ds.height} px"
    story += [Paragraph(T("Orthophoto (DOM) of {0} frames, {1} ({2:.0f} m × {3:.0f} m) at {4} m per pixel. "
                          "A single flight: add a later flight of the same reach to detect changes.").format(
        f.get("before_frames", "n/a"), size, w_m, h_m, _fmt(run.get("gsd"), ".3f")), S["body"]), Spacer(1, 3 * mm)]
    progress.update(0.2, "overview map")
    story += [MapFlowable(render_map(run_dir, "before", max_px=1600), PAGE_W - 2 * MARGIN, epsg,
                          title=T("Overview: DOM of the survey"), font=face, max_height=PAGE_H - 2 * MARGIN - 75 * mm)]
    story += [PageBreak(), Paragraph(T("Method and parameters"), S["h2"])]
    P = lambda text: Paragraph(text, S["small"])  # noqa: E731 - wrapped table cells
    rows = [[T("Parameter"), T("Value")],
            [T("POS refinement"), str(params.get("refine", "n/a"))],
            [T("POS accuracy assumed (1σ)"), P(T("GNSS 1.5 m horizontal, 1.0 m vertical, attitude 1.5° (non-RTK defaults; RTK flags override)"))],
            [T("Ground sampling distance"), f"{_fmt(run.get('gsd'), '.3f')} m"]]
    story += [_table(rows, [55 * mm, PAGE_W - 2 * MARGIN - 55 * mm], face=face)]
    progress.update(0.6, "accuracy")
    story += [Paragraph(T("Accuracy"), S["h2"]),
              _table(_accuracy_rows(f, ("before",), T), [90 * mm, 60 * mm], face=face),
              Paragraph(T(CHECK_TEXT), S["small"])]
    story += _geometry_warnings(f, S, T)
    reps = f.get("before_repairs", [])
    if reps:
        rows = [[T("image"), T("problem"), T("action")]] + [
            [r.get("image", ""), P(r.get("problem", "")), P(r.get("action", ""))] for r in reps[:40]]
        story += [Paragraph(T("POS check"), S["h2"]), _table(rows, [40 * mm, 70 * mm, 68 * mm], face=face)]
    chart = _residual_chart(run_dir, PAGE_W - 2 * MARGIN, T, face or "Helvetica")
    if chart is not None:
        story += [chart]
    story += [Paragraph(T("Limitations"), S["h2"]), Paragraph("• " + T(
        "Absolute accuracy: without ground control points the position, height (scale) and heading of a "
        "whole flight are only as good as the drone's GNSS; the refinement removes the seams between frames, "
        "but the map as a whole may be offset by metres from its true position."), S["body"])]

    _write_pdf(out, story, T("Waterway Inspector survey report — {0}").format(reach), f"Survey report {reach}", T, face)
    progress.update(1.0, "report written")
    return out


def _reach_name(run_dir: Path, params: dict, title: str | None) -> str:
    """The reach the report is about: the title given, the run's title, else the survey's folder."""
    return title or params.get("title") or f"Reach {Path(params.get('before', run_dir)).parent.name}"


def _write_pdf(out: Path, story: list, footer_text: str, title: str, T, face: str | None) -> None:
    """Lay out ``story`` on A4 with the footer (report name, page number), atomically."""
    def footer(canv, doc):
        canv.setFont(face or "Helvetica", 7)
        canv.drawString(MARGIN, 9 * mm, footer_text)
        canv.drawRightString(PAGE_W - MARGIN, 9 * mm, T("page {0}").format(doc.page))

    with atomic_path(out) as tmp:
        doc = SimpleDocTemplate(str(tmp), pagesize=A4, leftMargin=MARGIN, rightMargin=MARGIN,
                                topMargin=MARGIN, bottomMargin=MARGIN, title=title, author="Waterway Inspector")
        doc.build(story, onFirstPage=footer, onLaterPages=footer)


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


def _num(v) -> str:
    """A figure from changes.csv (text) or computed (float), with two decimals."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return "n/a" if f != f else f"{f:.2f}"


def _apply_review(run_dir: Path, review_path, include_false_alarms: bool,
                  T=lambda t: t):
    """The reviewed region list (the inspector's drawn, merged and split regions in place of
    the detected ones they cover) with class/severity/comment, grouped by class and severity,
    false alarms left out unless asked; and a sentence saying what was done."""
    from .review import CLASSES, FALSE_ALARM, load_reviews, reviewed_regions

    rows, attached = reviewed_regions(run_dir, load_reviews(review_path))
    out, false_alarms = [], 0
    for r in rows:
        rev = attached.get(int(r["id"]))
        if rev is not None and rev.reviewed:
            r.update({"class": rev.change_class, "severity": rev.severity, "comment": rev.comment})
        if r.get("class") == FALSE_ALARM and not include_false_alarms:
            false_alarms += 1
            continue
        out.append(r)
    order = {c: k for k, c in enumerate(CLASSES)}
    out.sort(key=lambda r: (order.get(r.get("class"), len(CLASSES)), -int(r.get("severity") or 0),
                            -float(r["area_m2"])))
    reviewed = sum(1 for r in out if r.get("class"))
    made = {k: sum(1 for r in rows if r["source"] == k) for k in ("manual", "merged", "split")}
    note = T("Inspector review: {0} of {1} listed regions reviewed; {2} unreviewed; {3} false alarm(s) left "
             "out. Regions are grouped by class, then severity (3 = most severe).").format(
        reviewed, len(out), len(out) - reviewed, false_alarms)
    if any(made.values()):
        note += " " + T("The inspector drew {0} region(s) by hand, made {1} by merging and {2} by splitting; "
                        "these replace the detected regions they cover.").format(
            made["manual"], made["merged"], made["split"])
    return out, note


def _atlas_page(run_dir: Path, r: dict, epsg, S, T=lambda t: t, face=None) -> list:
    xmin, ymin, xmax, ymax = (float(r[k]) for k in ("bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax"))
    side = max(xmax - xmin, ymax - ymin) * 1.6 + 10
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    b = (cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2)
    width = (PAGE_W - 2 * MARGIN) / 2 - 12 * mm
    chips = [MapFlowable(render_map(run_dir, k, b, max_px=600), width, epsg if k == "change" else None,
                         ticks=True, title=T(k), max_height=110 * mm, font=face) for k in ("before", "after", "change")]
    text = T("Region {0}: {1:.2f} m², centroid E {2} N {3} ({4:.6f}°, {5:.6f}°), mean D {6}, max D {7}").format(
        r["id"], float(r["area_m2"]), _num(r["centroid_e"]), _num(r["centroid_n"]), float(r["lat"]), float(r["lon"]),
        _num(r["mean_d"]), _num(r["max_d"]))
    if r.get("source") in ("manual", "merged", "split"):
        text += " " + {"manual": T("(drawn by the inspector)"), "merged": T("(merged by the inspector)"),
                       "split": T("(a part split off by the inspector)")}[r["source"]]
    if r.get("class"):
        text += " — " + T("<b>{0}</b>, severity {1}: {2}").format(T(r["class"]), r.get("severity") or "—",
                                                                  r.get("comment", ""))
    head = Paragraph(text, S["body"])
    grid = Table([[chips[0], chips[1]], [chips[2], ""]], colWidths=[(PAGE_W - 2 * MARGIN) / 2] * 2)
    return [PageBreak(), Paragraph(T("Atlas: region {0}").format(r["id"]), S["h2"]), KeepTogether([head, Spacer(1, 2 * mm), grid])]
