"""PDF change report, built section by section with reportlab (no display, no Qt).

Sections: title block, overview map with the region numbers, before/after/change thumbnails,
method and parameters, accuracy, statistics, region table, atlas pages of the most significant
regions (outlined), limitations. Regions smaller than the reporting minimum area are counted, not
listed. Maps are JPEG images with vector overlays (frame, coordinate ticks, scale bar, north
arrow, region outlines and numbers, EPSG) drawn by reportlab, so text stays text. The maps and
figures are in ``report_maps``, the page layout in ``report_layout``, the Chinese font and line
breaking in ``report_fonts``, the single-flight survey report in ``report_survey``.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence
from pathlib import Path

from reportlab.lib.units import mm
from reportlab.platypus import CondPageBreak, KeepInFrame, KeepTogether, PageBreak, Spacer, Table
from shapely.geometry import shape

from ..progress import Progress
from ..runfolder import RunFolder
from ..survey.reader import DEFAULT_STD_ATT, DEFAULT_STD_H, DEFAULT_STD_V
from .report_fonts import KinsokuParagraph as Paragraph
from .report_fonts import register_zh_font
from .report_layout import (
    MARGIN,
    PAGE_H,
    PAGE_W,
    ReportError,
    _crs_text,
    _fmt,
    _reach_name,
    _styles,
    _table,
    _write_pdf,
)
from .report_maps import MapFlowable, Outline, _legend, _residual_chart, render_map
from .report_survey import (
    CHECK_TEXT,
    _accuracy_rows,
    _geometry_warnings,
    _survey_report,
    dom_storage,
    verdict_paragraphs,
)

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
# Regions smaller than this are counted in the report's totals but neither listed nor mapped by
# number: the fragments a threshold leaves along seams and banks would fill pages of the table.
REPORT_MIN_AREA_M2 = 10.0


def _radiometry_text(method: str, change: dict, f: dict, T) -> str:
    if method == "irmad":
        rho = (f.get("irmad") or {}).get("rho")
        return T("by the IR-MAD fit itself") + (f" (ρ = {', '.join(f'{r:.3f}' for r in rho)})" if rho else "")
    return T("on") if change.get("normalize", True) else T("off (paper's plain variant)")


def load_regions_csv(run_dir: Path) -> list[dict[str, str]]:
    """The region list of ``changes.csv``, most significant first (larger first in older runs)."""
    rows = RunFolder(run_dir).region_rows()
    key = "significance" if rows and "significance" in rows[0] else "area_m2"
    return sorted(rows, key=lambda r: -float(r[key] or 0))


def build_report(run_dir: str | Path, out: str | Path | None = None, title: str | None = None,
                 operator: str | None = None, max_regions: int = 6, max_table_rows: int = 60,
                 progress: Progress | None = None, lang: str = "en", review: str | Path | None = None,
                 include_false_alarms: bool = False, min_report_area_m2: float = REPORT_MIN_AREA_M2) -> Path:
    """Write the PDF change report of a run folder (English, or Chinese with ``lang="zh"``).

    Detected regions below ``min_report_area_m2`` that the inspector has not classified are
    counted in one sentence instead of listed, numbered on the map and given atlas pages.
    """
    from ... import __version__
    from .report_i18n import translator

    T = translator(lang)
    face = register_zh_font() if lang == "zh" else None

    run_dir = Path(run_dir)
    progress = progress or Progress()
    out = Path(out) if out else run_dir / "report.pdf"
    names = RunFolder(run_dir)
    run = names.load_run()
    f = run["figures"]
    params = run["parameters"]
    if "after" in params and not params["after"]:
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
    else:
        regions = _with_geometry(run_dir, regions)
    regions, small = split_by_area(regions, min_report_area_m2)
    small_note = (T("{0} regions below {1:g} m² not listed, total {2:.2f} m².").format(
        len(small), min_report_area_m2, sum(float(r["area_m2"]) for r in small)) if small else None)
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
    if small_note:
        story += [Paragraph(small_note, S["body"]), Spacer(1, 3 * mm)]
    story += verdict_paragraphs(f, S, T)
    if review_note:
        story += [Paragraph(review_note, S["body"]), Spacer(1, 2 * mm)]
    progress.update(0.15, "overview map")
    story += [_overview(run_dir, regions[:max_table_rows], f.get("class_bounds"), epsg, S, T, face)]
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
            [T("POS accuracy assumed (1σ)"), P(T("GNSS {0:g} m horizontal, {1:g} m vertical, attitude {2:g}° (non-RTK defaults; RTK flags override)")
                                                  .format(DEFAULT_STD_H, DEFAULT_STD_V, DEFAULT_STD_ATT))],
            [T("Change method"), P(T(METHOD_TEXT.get(method, method)))],
            [T("Change magnitude D"), P(T(UNIT_TEXT.get(method, "")))],
            [T("Band weights (R, G, B)"), ", ".join(f"{w:g}" for w in change.get("weights", [1, 1, 1]))
             if method == "difference" else T("not used by IR-MAD")],
            [T("Threshold"), P(thr_text)],
            [T("Minimum region area"), f"{change.get('min_area_m2', 'n/a')} " + T("m²")],
            [T("Reporting minimum area"), P(T("{0:g} m² (smaller regions are counted in the totals, not listed)")
                                            .format(min_report_area_m2))],
            [T("Radiometric normalisation"), P(_radiometry_text(method, change, f, T))],
            [T("Co-registration of the epochs"), T("affine + local shift field") if change.get("coregister", True) else T("off")],
            [T("Ground sampling distance"), f"{_fmt(run.get('gsd'), '.3f')} m"],
            [T("DOM storage"), dom_storage(run_dir, T)]]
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
    # The table follows the accuracy section when a header and a few rows fit under it.
    story += [CondPageBreak(50 * mm), Paragraph(T("Statistics and changed regions"), S["h2"]), Paragraph(summary, S["body"])]
    if regions and review_note:
        rows = [[T(h) for h in ("id", "class", "sev.", "area m²", "centroid E", "centroid N", "mean D", "comment")]]
        made = {"manual": T("drawn"), "merged": T("merged"), "split": T("split")}
        rows += [[r["id"], T(r.get("class") or "unreviewed") + (f" ({made[r['source']]})" if r.get("source") in made else ""),
                  r.get("severity") or "", _num(r["area_m2"]), _num(r["centroid_e"]), _num(r["centroid_n"]),
                  _num(r["mean_d"]), Paragraph(r.get("comment", ""), S["small"])] for r in regions]
        story += [_table(rows, [10 * mm, 33 * mm, 9 * mm, 18 * mm, 23 * mm, 25 * mm, 14 * mm, 46 * mm], face=face,
                         compact=True)]
    elif regions:
        rows = [[T(h) for h in ("id", "signif.", "area m²", "centroid E", "centroid N", "lat", "lon", "mean D")]]
        rows += [[r["id"], _num(r.get("significance", "")), r["area_m2"], r["centroid_e"], r["centroid_n"],
                  f"{float(r['lat']):.6f}", f"{float(r['lon']):.6f}", r["mean_d"]] for r in regions[:max_table_rows]]
        story += [_table(rows, [10 * mm, 17 * mm, 18 * mm, 25 * mm, 27 * mm, 22 * mm, 24 * mm, 17 * mm], face=face,
                         compact=True)]
        if len(regions) > max_table_rows:
            story += [Paragraph(T("The {0} most significant of {1} regions are listed (significance = area × "
                                  "mean D / threshold); {2} more are in changes.csv and changes.geojson in the "
                                  "run folder.").format(max_table_rows, len(regions), len(regions) - max_table_rows),
                                S["small"])]
    else:
        story += [Paragraph(T("No region to list."), S["body"])]
    if small_note:
        story += [Paragraph(small_note, S["small"])]
    outlines = [Outline(shape(r["geometry"]), str(r["id"])) for r in regions if r.get("geometry")]
    for k, r in enumerate(regions[:max_regions]):
        progress.update(0.6 + 0.35 * k / max(1, min(max_regions, len(regions))), f"atlas {k + 1}")
        story += _atlas_page(run_dir, r, epsg, S, T, face, outlines)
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


def _overview(run_dir: Path, regions: list[dict], bounds: list[float] | None, epsg, S, T, face) -> KeepInFrame:
    """The overview map with the regions numbered, its legend and notes beside it (below it when
    the map is wider than tall), shrunk to the rest of the first page rather than pushed to the
    next one, which would leave the first empty."""
    overview = render_map(run_dir, "change", max_px=1600)
    h, w = overview.rgb.shape[:2]
    wide = w > 0.8 * h
    numbered = [Outline(shape(r["geometry"]), str(r["id"])) for r in regions if r.get("geometry")]
    ov = MapFlowable(overview, PAGE_W - 2 * MARGIN - (12 if wide else 74) * mm, epsg, font=face,
                     title=T("Overview: after DOM with the change classes"),
                     max_height=PAGE_H - 2 * MARGIN - 75 * mm, outlines=numbered)
    legend = ([Paragraph(f"<b>{T('Legend')}</b>", S["small"]), Spacer(1, 1 * mm), _legend(bounds, T, face or "Helvetica")]
              if bounds else [])
    notes = [Paragraph(T("Coordinates in metres, EPSG:{0}. Transparent: below the "
                         "threshold; white: outside the coverage.").format(epsg), S["small"])]
    if numbered:
        notes += [Spacer(1, 2 * mm), Paragraph(T("Outlined in blue: the regions of the table, with their numbers."),
                                               S["small"])]
    top = [("VALIGN", (0, 0), (-1, -1), "TOP")]
    if wide:
        block = [ov, Spacer(1, 2 * mm), Table([[legend, notes]], colWidths=[66 * mm, PAGE_W - 2 * MARGIN - 66 * mm], style=top)]
    else:
        block = [Table([[ov, legend + [Spacer(1, 3 * mm)] + notes]], colWidths=[PAGE_W - 2 * MARGIN - 62 * mm, 62 * mm],
                       style=top)]
    return KeepInFrame(0, 0, block, mode="shrink")


def split_by_area(regions: list[dict], min_area_m2: float) -> tuple[list[dict], list[dict]]:
    """The regions to list and those below ``min_area_m2`` to count only; a region the inspector
    drew, merged, split or gave a class is listed whatever its size (their judgement is never
    dropped from the report)."""
    keep, small = [], []
    for r in regions:
        chosen = r.get("class") or r.get("source", "detected") != "detected"
        (keep if chosen or float(r["area_m2"]) >= min_area_m2 else small).append(r)
    return keep, small


def _with_geometry(run_dir: Path, regions: list[dict]) -> list[dict]:
    """``changes.csv``'s rows with their polygons in the working CRS (``geometry``) from
    ``changes.geojson``; a row without one is kept without."""
    from .review import region_geometries

    geoms = region_geometries(run_dir) if regions else {}
    return [dict(r, geometry=geoms.get(int(float(r["id"])))) for r in regions]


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


def _atlas_page(run_dir: Path, r: dict, epsg, S, T=lambda t: t, face=None, outlines: Sequence[Outline] = ()) -> list:
    """A page of one region: its figures, and the before, after and change maps around it with
    the region outlined (heavier) among its numbered neighbours."""
    xmin, ymin, xmax, ymax = (float(r[k]) for k in ("bbox_xmin", "bbox_ymin", "bbox_xmax", "bbox_ymax"))
    side = max(xmax - xmin, ymax - ymin) * 1.6 + 10
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    b = (cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2)
    width = (PAGE_W - 2 * MARGIN) / 2 - 12 * mm
    here = [Outline(o.geometry, o.label, emphasis=o.label == str(r["id"])) for o in outlines]
    chips = [MapFlowable(render_map(run_dir, k, b, max_px=600), width, epsg if k == "change" else None,
                         ticks=True, title=T(k), max_height=110 * mm, font=face, outlines=here)
             for k in ("before", "after", "change")]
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
