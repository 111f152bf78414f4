"""The single-flight survey report (the baseline of a reach: its DOM and how well its frames
fit together), and the accuracy section (seam errors, check points, geometry warnings) that
the change report reuses.

Kept apart from the change report so each report module stays readable; it imports the maps
and the layout, never ``report``.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import rasterio
from reportlab.lib.units import mm
from reportlab.platypus import PageBreak, Spacer

from ..ortho import cog
from ..progress import Progress
from ..runfolder import RunFolder
from .report_fonts import KinsokuParagraph as Paragraph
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
from .report_maps import MapFlowable, _residual_chart, render_map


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
                out.append(Paragraph(f"<b>{T(e)}</b>" + T(": ") + T("{0} frame(s) {1}: {2}").format(
                    len(names), text, ", ".join(names[:12]) + (" …" if len(names) > 12 else "")), S["small"]))
    return out


VERDICT_COLOURS = {"fit": "#1a7f37", "visible seams": "#b35900", "not usable": "#c00000",
                   "unverified": "#b35900"}


def verdict_paragraphs(f: dict, S, T) -> list:
    """The map's verdict per epoch (georef.verdict), in colour, for the report's first page."""
    out = []
    for e in ("before", "after"):
        v = f.get(f"{e}_verdict")
        if not v:
            continue
        blame = (" " + T("Frames to blame: {0}.").format(", ".join(v["frames"][:12]))) if v.get("frames") else ""
        colour = VERDICT_COLOURS.get(v["verdict"], "#000000")
        out.append(Paragraph(f"<b>{T(e.capitalize())}</b>" + T(": ") + T("map <font color='{0}'><b>{1}</b></font> ({2}).").format(
            colour, T(v["text"]), v["reason"]) + blame, S["body"]))
    return out


def _model_rows(f: dict, epochs: tuple[str, ...], T) -> list[list[str]]:
    """The error model the refinement estimated from the ties, beside the assumed one."""
    rows = []
    for key, label, unit in (("noise_yaw_deg", "Yaw noise per exposure, estimated / assumed", "°"),
                             ("noise_tilt_deg", "Tilt noise per exposure, estimated / assumed", "°"),
                             ("noise_v_m", "Height noise per exposure, estimated / assumed", " m"),
                             ("tie_px", "Tie point noise, estimated / assumed", " px")):
        cells = []
        for e in epochs:
            em = f.get(f"{e}_error_model")
            cells.append(f"{em['estimated'][key]:.2f} / {em['assumed'][key]:.2f}{unit}" if em else "n/a")
        rows.append([T(label)] + cells)
    rows.append([T("Ground against the take-off point (m)")] +
                [_fmt(f[f"{e}_error_model"]["ground_offset_m"], "+.2f") if f.get(f"{e}_error_model") else "n/a"
                 for e in epochs])
    rows.append([T("Ground slope (%), up towards (grid °)")] +
                [_slope(f[f"{e}_error_model"].get("ground_tilt"), T) if f.get(f"{e}_error_model") else "n/a"
                 for e in epochs])
    rows.append([T("Normalised residuals, chi-square / dof")] +
                [_fmt(f[f"{e}_error_model"].get("chi2", {}).get("ratio")) if f.get(f"{e}_error_model") else "n/a"
                 for e in epochs])
    return rows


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
    return rows + _model_rows(f, epochs, T)


def dom_storage(run_dir: Path, T) -> str:
    """How the run's DOMs are stored, read off the before DOM itself (not the parameters: a
    report made without redoing the DOMs still says what the files are)."""
    path = RunFolder(run_dir).dom("before")
    if not path.exists():
        return "n/a"
    c = cog.compression_of(path)
    if c == "jpeg":
        return T("JPEG (YCbCr, lossy)")
    return T("lossless ({0})").format(c.upper() or "uncompressed")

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
    story += verdict_paragraphs(f, S, T)
    progress.update(0.2, "overview map")
    story += [MapFlowable(render_map(run_dir, "before", max_px=1600), PAGE_W - 2 * MARGIN, epsg,
                          title=T("Overview: DOM of the survey"), font=face, max_height=PAGE_H - 2 * MARGIN - 75 * mm)]
    story += [PageBreak(), Paragraph(T("Method and parameters"), S["h2"])]
    P = lambda text: Paragraph(text, S["small"])  # noqa: E731 - wrapped table cells
    rows = [[T("Parameter"), T("Value")],
            [T("POS refinement"), str(params.get("refine", "n/a"))],
            [T("POS accuracy assumed (1σ)"), P(T("GNSS 1.5 m horizontal, 1.0 m vertical, attitude 1.5° (non-RTK defaults; RTK flags override)"))],
            [T("Ground sampling distance"), f"{_fmt(run.get('gsd'), '.3f')} m"],
            [T("DOM storage"), dom_storage(run_dir, T)]]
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


def _slope(gt: dict | None, T) -> str:
    """The ground's slope cell: per cent with its sigma and the uphill direction, or "level"
    with the slope found and not seen."""
    if not gt:
        return "n/a"
    if not gt.get("applied", True):
        return f"{T('level')} ({gt['percent']:.2f} ± {gt['sigma_percent']:.2f})"
    return f"{gt['percent']:.2f} ± {gt['sigma_percent']:.2f}, {gt['uphill_deg']:.0f}°"
