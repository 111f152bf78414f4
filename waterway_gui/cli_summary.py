"""What ``run``, ``demo`` and ``refine`` print of a run's figures: the seams, the check points, the
error model and the map's verdict (a ``warning:`` line unless fit), the POS repairs, the detection."""

from __future__ import annotations

from .cli_output import say
from .core.runfolder import RunFolder


def _print_run(doc: dict, out) -> None:
    from .core.georef.check import check_line

    f = doc["figures"]
    for name in ("before", "after"):
        if f"{name}_seam_raw" not in f:
            continue
        s = f[f"{name}_seam_raw"]
        med = "n/a" if s["median_px"] is None else f"{s['median_px']:.2f}"
        p95 = "n/a" if s["p95_px"] is None else f"{s['p95_px']:.2f}"
        r = f.get(f"{name}_seam_refined", s)
        rmed = "n/a" if r["median_px"] is None else f"{r['median_px']:.2f}"
        rp95 = "n/a" if r["p95_px"] is None else f"{r['p95_px']:.2f}"
        print(f"{name}: {f[f'{name}_frames']} frames, seam error raw median {med} px / p95 {p95} px,"
              f" refined median {rmed} px / p95 {rp95} px")
        if f.get(f"{name}_seam_check"):
            print(check_line(name, f[f"{name}_seam_check"]))
        _print_model(name, f)
        reps = f.get(f"{name}_repairs", [])
        print(f"{name}: {len(reps)} POS repair(s)" + ("" if reps else " (no gross error found)"))
        for r in reps[:20]:
            print(f"  {r['image']}: {r['problem']} -> {r['action']}")
    if "coreg_shift_px" in f:
        _print_detection(f)
    run = RunFolder(out)
    names = [p.name for p in run.rasters() + [run.changes_geojson, run.changes_csv, run.report_pdf, run.run_json]
             if p.exists()]
    print(f"outputs in {out} (EPSG:{doc['crs_epsg']}): {' '.join(names)}")
    if doc.get("deliverables"):
        print(f"in the output CRS EPSG:{doc['output_crs_epsg']}: {' '.join(doc['deliverables'])}")


def _print_model(name: str, f: dict) -> None:
    """The estimated error model and the map's verdict (a ``warning:`` line unless fit)."""
    key = f"{name}_" if name else "_"
    em = f.get(f"{key}error_model")
    if em:
        e = em["estimated"]
        chi = em.get("chi2", {})
        print(f"{name + ': ' if name else ''}error model from the ties ({em['rounds']} rounds): yaw "
              f"{e['noise_yaw_deg']:.2f}°, tilt {e['noise_tilt_deg']:.2f}°, height {e['noise_v_m']:.2f} m "
              f"per exposure, ties {e['tie_px']:.2f} px; ground {em['ground_offset_m']:+.2f} m against the "
              f"take-off point" + _slope_text(em.get("ground_tilt"))
              + (f"; chi2/dof {chi['ratio']:.2f}" if chi else ""))
    print_verdict(name, f.get(f"{key}verdict"))


def _slope_text(gt: dict | None) -> str:
    """The ground's slope in the error-model line: applied, or found and not seen (level)."""
    if not gt:
        return ""
    if gt.get("applied", True):
        return f", sloping {gt['percent']:.2f} ± {gt['sigma_percent']:.2f} % up towards {gt['uphill_deg']:.0f}°"
    return f", level (a slope of {gt['percent']:.2f} ± {gt['sigma_percent']:.2f} % not seen)"


def print_verdict(name: str, v: dict | None) -> None:
    """The map's verdict of epoch ``name``: a ``warning:`` line naming the figure and the frames
    to blame unless it is fit, else the verdict and its figure."""
    from .core.georef.verdict import verdict_line

    line = verdict_line(name, v) if v else None
    if line:
        say(f"warning: {line}")
    elif v:
        print(f"{name + ': ' if name else ''}map {v['text']}: {v['reason']}")


def _print_detection(f: dict) -> None:
    print(f"co-registration shift {f['coreg_shift_px'][0]:+.2f},{f['coreg_shift_px'][1]:+.2f} px, residual "
          f"{'n/a' if f['coreg_residual_px'] is None else format(f['coreg_residual_px'], '.2f')} px; threshold {f['threshold']:.2f} ({f['threshold_method']}); "
          f"{f['regions']} changed regions, {f['changed_area_m2']:.1f} m2")
