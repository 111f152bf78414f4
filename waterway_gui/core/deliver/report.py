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
from collections.abc import Callable, Sequence
from pathlib import Path

from reportlab.lib.units import mm
from reportlab.platypus import CondPageBreak, KeepInFrame, KeepTogether, PageBreak, Spacer, Table
from shapely.geometry import shape

from ..change.outputs import coverage_share_pct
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
# The report's last section: what the change map cannot tell.
LIMITATIONS = (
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
    "balance between the flights, but not a different exposure of each frame.",
)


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
    from .report_i18n import translator

    T = translator(lang)
    face = register_zh_font() if lang == "zh" else None
    run_dir = Path(run_dir)
    progress = progress or Progress()
    out = Path(out) if out else run_dir / "report.pdf"
    names = RunFolder(run_dir)
    run = names.load_run()
    params = run["parameters"]
    if "after" in params and not params["after"]:
        return _survey_report(run_dir, run, out, title, operator, progress, T, face)
    for need in (names.dom("after"), names.dom("before"), names.change_color):
        if not need.exists():
            raise ReportError(f"missing {need.name}: run the pipeline first", run_dir)
    report = ChangeReport(run_dir, run, T, face, progress, max_regions=max_regions, max_table_rows=max_table_rows,
                          min_report_area_m2=min_report_area_m2)
    report.load_regions(review, include_false_alarms)
    story = report.story(title, operator)
    _write_pdf(out, story, T("Waterway Inspector change report — {0}").format(report.reach),
               f"Change report {report.reach}", T, face)
    progress.update(1.0, "report written")
    return out


class ChangeReport:
    """The change report of one run folder, one method per section (OpenSfM's report is the
    model): each returns its flowables, :meth:`story` puts them in order."""

    def __init__(self, run_dir: Path, run: dict, T: Callable[[str], str], face: str | None, progress: Progress,
                 max_regions: int = 6, max_table_rows: int = 60,
                 min_report_area_m2: float = REPORT_MIN_AREA_M2) -> None:
        self.run_dir, self.run, self.T, self.face, self.progress = run_dir, run, T, face, progress
        self.max_regions, self.max_table_rows, self.min_report_area_m2 = max_regions, max_table_rows, min_report_area_m2
        self.names = RunFolder(run_dir)
        self.f = run["figures"]
        self.params = run["parameters"]
        self.change = self.params.get("change", {})
        self.epsg = run.get("crs_epsg")
        self.S = _styles(face)
        self.regions: list[dict] = []
        self.small_note: str | None = None
        self.review_note: str | None = None
        self.reach = ""

    def load_regions(self, review: str | Path | None, include_false_alarms: bool) -> None:
        """The regions to list (reviewed when there is a review), and the sentence counting the
        small ones left out."""
        T = self.T
        regions = load_regions_csv(self.run_dir)
        if review is not None or self.names.review_json.exists():
            regions, self.review_note = _apply_review(self.run_dir, review or self.names.review_json,
                                                      include_false_alarms, T)
        else:
            regions = _with_geometry(self.run_dir, regions)
        self.regions, small = split_by_area(regions, self.min_report_area_m2)
        self.small_note = (T("{0} regions below {1:g} m² not listed, total {2:.2f} m².").format(
            len(small), self.min_report_area_m2, sum(float(r["area_m2"]) for r in small)) if small else None)

    def story(self, title: str | None, operator: str | None) -> list:
        """Every section in order."""
        self.reach = _reach_name(self.run_dir, self.params, title)
        self.progress.update(0.05, "title")
        story = self.title_block(operator)
        self.progress.update(0.15, "overview map")
        story += [_overview(self.run_dir, self.regions[:self.max_table_rows], self.f.get("class_bounds"), self.epsg,
                            self.S, self.T, self.face)]
        self.progress.update(0.35, "thumbnails")
        story += self.thumbnails()
        story += self.method_and_parameters()
        story += self.accuracy()
        self.progress.update(0.55, "region table")
        story += self.statistics()
        story += self.atlas()
        story += self.limitations()
        return story

    def summary(self) -> str:
        """One sentence: how many regions changed and how much of the common coverage."""
        T, f = self.T, self.f
        n_reg = int(f.get("regions", len(self.regions)))
        area = float(f.get("changed_area_m2", sum(float(r["area_m2"]) for r in self.regions)))
        cover = float(f.get("common_area_m2") or 0.0)
        if not n_reg:
            return T("<b>No change was detected</b> above the threshold in the common coverage.")
        share = coverage_share_pct(area, cover)
        return (T("<b>{0} changed regions</b>, {1:.2f} m² changed").format(n_reg, area)
                + (T(" ({0:.2f} % of the {1:.0f} m² common coverage).").format(share, cover)
                   if share is not None else "."))

    def title_block(self, operator: str | None) -> list:
        """The title, the surveys' dates, operator, software and CRS, the summary and verdict."""
        from ... import __version__

        T, S, f, run = self.T, self.S, self.f, self.run
        story = [Paragraph(T("Change report: {0}").format(self.reach), S["h1"])]
        tb = [[T("Before survey"), str(f.get("before_start", "n/a"))[:19], T("After survey"),
               str(f.get("after_start", "n/a"))[:19]],
              [T("Operator"), operator or "—", T("Report date"), dt.date.today().isoformat()],
              [T("Software"), run.get("software", f"waterway-inspector {__version__}"), T("CRS"), _crs_text(run, T)]]
        story += [_table(tb, [28 * mm, 58 * mm, 28 * mm, 58 * mm], header=False, font=8, face=self.face),
                  Spacer(1, 4 * mm)]
        story += [Paragraph(self.summary(), S["body"]), Spacer(1, 3 * mm)]
        if self.small_note:
            story += [Paragraph(self.small_note, S["body"]), Spacer(1, 3 * mm)]
        story += verdict_paragraphs(f, S, T)
        if self.review_note:
            story += [Paragraph(self.review_note, S["body"]), Spacer(1, 2 * mm)]
        return story

    def thumbnails(self) -> list:
        """The before, after and change maps side by side."""
        T = self.T
        thumbs = [MapFlowable(render_map(self.run_dir, k, max_px=700), (PAGE_W - 2 * MARGIN) / 3 - 4 * mm, None,
                              ticks=False, title=T(k), max_height=95 * mm, font=self.face)
                  for k in ("before", "after", "change")]
        return [PageBreak(), Paragraph(T("Before, after and change"), self.S["h2"]),
                Table([thumbs], colWidths=[(PAGE_W - 2 * MARGIN) / 3] * 3)]

    def method_and_parameters(self) -> list:
        """The table of the method and the parameters that made the change map."""
        T, f, params, change = self.T, self.f, self.params, self.change
        thr_method = f.get("threshold_method", change.get("threshold"))
        P = lambda text: Paragraph(text, self.S["small"])  # noqa: E731 - wrapped table cells
        method = f.get("change_method", change.get("method", "difference"))
        grow = f.get("grow_threshold")
        thr_text = f"{_fmt(f.get('threshold'))} ({thr_method})" + (
            T("; regions grown down to {0}").format(_fmt(grow))
            if grow is not None and grow < (f.get("threshold") or 0) else "")
        rows = [[T("Parameter"), T("Value")],
                [T("POS refinement"), str(params.get("refine", "n/a"))],
                [T("POS accuracy assumed (1σ)"),
                 P(T("GNSS {0:g} m horizontal, {1:g} m vertical, attitude {2:g}° (non-RTK defaults; RTK flags "
                     "override)").format(DEFAULT_STD_H, DEFAULT_STD_V, DEFAULT_STD_ATT))],
                [T("Change method"), P(T(METHOD_TEXT.get(method, method)))],
                [T("Change magnitude D"), P(T(UNIT_TEXT.get(method, "")))],
                [T("Band weights (R, G, B)"), ", ".join(f"{w:g}" for w in change.get("weights", [1, 1, 1]))
                 if method == "difference" else T("not used by IR-MAD")],
                [T("Threshold"), P(thr_text)],
                [T("Minimum region area"), f"{change.get('min_area_m2', 'n/a')} " + T("m²")],
                [T("Reporting minimum area"), P(T("{0:g} m² (smaller regions are counted in the totals, not "
                                                  "listed)").format(self.min_report_area_m2))],
                [T("Radiometric normalisation"), P(_radiometry_text(method, change, f, T))],
                [T("Co-registration of the epochs"),
                 T("affine + local shift field") if change.get("coregister", True) else T("off")],
                [T("Ground sampling distance"), f"{_fmt(self.run.get('gsd'), '.3f')} m"],
                [T("DOM storage"), dom_storage(self.run_dir, T)]]
        return [Paragraph(T("Method and parameters"), self.S["h2"]),
                _table(rows, [55 * mm, PAGE_W - 2 * MARGIN - 55 * mm], face=self.face)]

    def accuracy(self) -> list:
        """Check points, co-registration residual, geometry warnings and the residual chart."""
        T, S, f = self.T, self.S, self.f
        acc = _accuracy_rows(f, ("before", "after"), T)
        acc.append([T("Co-registration residual (px)"), _fmt(f.get("coreg_residual_px")), ""])
        story = [Paragraph(T("Accuracy"), S["h2"]), _table(acc, [70 * mm, 50 * mm, 50 * mm], face=self.face),
                 Paragraph(T(CHECK_TEXT), S["small"])]
        story += _geometry_warnings(f, S, T)
        chart = _residual_chart(self.run_dir, PAGE_W - 2 * MARGIN, T, self.face or "Helvetica")
        if chart is not None:
            story += [chart]
        return story

    def statistics(self) -> list:
        """The summary again and the region table (reviewed or as detected)."""
        T, S, regions = self.T, self.S, self.regions
        # The table follows the accuracy section when a header and a few rows fit under it.
        story = [CondPageBreak(50 * mm), Paragraph(T("Statistics and changed regions"), S["h2"]),
                 Paragraph(self.summary(), S["body"])]
        if regions and self.review_note:
            story += [self._reviewed_table()]
        elif regions:
            story += self._detected_table()
        else:
            story += [Paragraph(T("No region to list."), S["body"])]
        if self.small_note:
            story += [Paragraph(self.small_note, S["small"])]
        return story

    def _reviewed_table(self) -> Table:
        """Every reviewed region: class, severity, figures and the inspector's comment."""
        T, S = self.T, self.S
        rows = [[T(h) for h in ("id", "class", "sev.", "area m²", "centroid E", "centroid N", "mean D", "comment")]]
        made = {"manual": T("drawn"), "merged": T("merged"), "split": T("split")}
        rows += [[r["id"], T(r.get("class") or "unreviewed") + (f" ({made[r['source']]})" if r.get("source") in made
                                                               else ""),
                  r.get("severity") or "", _num(r["area_m2"]), _num(r["centroid_e"]), _num(r["centroid_n"]),
                  _num(r["mean_d"]), Paragraph(r.get("comment", ""), S["small"])] for r in self.regions]
        return _table(rows, [10 * mm, 33 * mm, 9 * mm, 18 * mm, 23 * mm, 25 * mm, 14 * mm, 46 * mm], face=self.face,
                      compact=True)

    def _detected_table(self) -> list:
        """The most significant detected regions, and where the rest are."""
        T, regions, n = self.T, self.regions, self.max_table_rows
        rows = [[T(h) for h in ("id", "signif.", "area m²", "centroid E", "centroid N", "lat", "lon", "mean D")]]
        rows += [[r["id"], _num(r.get("significance", "")), r["area_m2"], r["centroid_e"], r["centroid_n"],
                  f"{float(r['lat']):.6f}", f"{float(r['lon']):.6f}", r["mean_d"]] for r in regions[:n]]
        story = [_table(rows, [10 * mm, 17 * mm, 18 * mm, 25 * mm, 27 * mm, 22 * mm, 24 * mm, 17 * mm],
                        face=self.face, compact=True)]
        if len(regions) > n:
            story += [Paragraph(T("The {0} most significant of {1} regions are listed (significance = area × "
                                  "mean D / threshold); {2} more are in changes.csv and changes.geojson in the "
                                  "run folder.").format(n, len(regions), len(regions) - n), self.S["small"])]
        return story

    def atlas(self) -> list:
        """A page for each of the most significant regions."""
        regions = self.regions
        outlines = [Outline(shape(r["geometry"]), str(r["id"])) for r in regions if r.get("geometry")]
        story = []
        for k, r in enumerate(regions[:self.max_regions]):
            self.progress.update(0.6 + 0.35 * k / max(1, min(self.max_regions, len(regions))), f"atlas {k + 1}")
            story += _atlas_page(self.run_dir, r, self.epsg, self.S, self.T, self.face, outlines)
        return story

    def limitations(self) -> list:
        """What the change map cannot tell."""
        story = [PageBreak(), Paragraph(self.T("Limitations"), self.S["h2"])]
        return story + [Paragraph("• " + self.T(text), self.S["body"]) for text in LIMITATIONS]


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
