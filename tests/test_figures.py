"""The figures that come with the maps (issue 42): each test states a property of a reported
number, not a line of the code that computes it, so that a small wrong change to that code
fails here.

- the check figure is independent: the solver never receives a held-out tie;
- the RTS smoothed covariance is the batch solution's inverse information, and the sigmas of
  the refined POS are those of the adjustment (within 2x) and no larger than the prior;
- a hemisphere letter, in any spelling the parser accepts, gives the angle its sign;
- every figure printed on the change report is the one run.json holds;
- every figure the CLI summary, the report and the GUI panes show is run.json's, alike in each.

``bench/mutation.py --issue`` puts the four hand-made bugs of the issue into a copy of the
package, one at a time, and checks that this file catches each.
"""

from __future__ import annotations

import inspect
import json
import os
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from waterway_gui.core.georef.blocks import make_ground
from waterway_gui.core.refine import epoch
from waterway_gui.core.refine.ekf import _Window
from waterway_gui.core.refine.model import PosBase
from waterway_gui.core.refine.run import refine_survey
from waterway_gui.core.survey.metadata import gps_degrees
from waterway_gui.core.survey.pos import parse_angle, read_pos_csv
from waterway_gui.core.survey.reader import read_survey

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")   # the GUI panes of section 5


def _argument(func, name: str, args: tuple, kwargs: dict):
    """The value a call ``func(*args, **kwargs)`` gives to the parameter ``name``."""
    return inspect.signature(func).bind(*args, **kwargs).arguments[name]


@pytest.fixture(scope="module")
def refined_epoch(sim_small):
    """``refine_epoch`` on the small survey's first epoch with spies on what it hands the solver
    (``refine_survey``) and the check figure (``check_refinement``): both run as they are."""
    s = read_survey(sim_small / "before")
    g = make_ground(s)
    seen: dict[str, list] = {"solver": [], "check": []}
    real_refine, real_check = epoch.refine_survey, epoch.check_refinement

    def refine_spy(*args, **kwargs):
        seen["solver"].append(list(_argument(real_refine, "ties", args, kwargs)))
        return real_refine(*args, **kwargs)

    def check_spy(*args, **kwargs):
        seen["check"].append(list(_argument(real_check, "held_out", args, kwargs)))
        return real_check(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(epoch, "refine_survey", refine_spy)
        mp.setattr(epoch, "check_refinement", check_spy)
        res = epoch.refine_epoch(s, g)
    return res, g, seen


def _tie_keys(ties) -> set[tuple]:
    """Each tie as (pair, its pixel in frame i to 0.1 px): SIFT keeps a keypoint once per
    dominant orientation, so a tie at the same spot is the same check point."""
    return {(t.i, t.j, float(u), float(v)) for t in ties for u, v in np.round(t.uv_i, 1)}


# --- 1. The check figure: held-out ties never reach the solver ------------------------------

def test_solver_never_receives_a_held_out_tie(refined_epoch):
    res, _, seen = refined_epoch
    assert len(seen["solver"]) == 1 and len(seen["check"]) == 1
    given_to_solver, held_out = seen["solver"][0], seen["check"][0]
    held = _tie_keys(held_out)
    assert sum(t.count for t in held_out) > 0 and held            # there are check points
    assert sum(t.count for t in given_to_solver) > 0               # and ties to solve with
    leaked = held & _tie_keys(given_to_solver)
    assert not leaked, f"{len(leaked)} held-out ties given to the solver, e.g. {sorted(leaked)[:3]}"
    # the check points are ties of this epoch, and the figure was measured on them
    assert held <= _tie_keys(res.ties)
    assert res.check.count >= sum(t.count for t in held_out if t.count >= 2)


# --- 2. The sigmas: RTS smoothing is the batch solution ------------------------------------

def _spd(rng: np.random.Generator, scale: float) -> np.ndarray:
    a = rng.normal(size=(6, 6))
    return scale ** 2 * (a @ a.T / 6 + 0.5 * np.eye(6))


def _gaussian_chain(leave_last: bool):
    """A linear-Gaussian chain built the way the filter builds its window (a bias that moves
    on, each exposure bias plus noise, pair observations between exposures, variables
    eliminated after their last observation), and the same model as one batch problem."""
    rng = np.random.default_rng(42)
    n, bias = 6, 100                       # exposures 0..n-1, bias at exposure k: 100 + k
    index: dict[int, int] = {}             # variable -> block in the batch vector

    def col(v: int) -> slice:
        index.setdefault(v, len(index))
        return slice(6 * index[v], 6 * index[v] + 6)

    factors: list[tuple[dict[int, np.ndarray], np.ndarray]] = []   # rows J per variable, weight W
    observations: list[tuple[list[int], np.ndarray, np.ndarray]] = []
    win = _Window()
    pairs = {k: [k - 1] + ([k - 3] if k >= 3 else []) for k in range(1, n)}
    last = {j: max([k for k, ps in pairs.items() if j in ps] + [j]) for j in range(n)}
    for k in range(n):
        if k == 0:
            Q = _spd(rng, 1.5)
            win.add(bias, {}, Q)
            factors.append(({bias: np.eye(6)}, np.linalg.inv(Q)))
        else:
            phi = np.diag(rng.uniform(0.8, 1.0, 6))
            Q = _spd(rng, 0.3)
            win.add(bias + k, {bias + k - 1: phi}, Q)
            factors.append(({bias + k - 1: -phi, bias + k: np.eye(6)}, np.linalg.inv(Q)))
            win.eliminate(bias + k - 1)
        Q = _spd(rng, 0.35)
        win.add(k, {bias + k: np.eye(6)}, Q)
        factors.append(({bias + k: -np.eye(6), k: np.eye(6)}, np.linalg.inv(Q)))
        for j in pairs.get(k, []):
            H = rng.normal(size=(4, 12))
            R_inv = np.diag(1.0 / rng.uniform(0.05, 0.2, 4) ** 2)
            z = rng.normal(size=4)
            A, b = H.T @ R_inv @ H, H.T @ R_inv @ z
            win.update([k, j], A, b)
            observations.append(([k, j], A, b))
        for j in [v for v in list(win.ids) if v < n and last[v] <= k]:
            win.eliminate(j)
    if not leave_last:
        win.eliminate(bias + n - 1)
    variables = list(range(n)) + [bias + k for k in range(n)]
    for v in variables:
        col(v)
    dim = 6 * len(index)
    info, eta = np.zeros((dim, dim)), np.zeros(dim)
    for rows, W in factors:
        J = np.zeros((6, dim))
        for v, block in rows.items():
            J[:, col(v)] = block
        info += J.T @ W @ J
    for ids, A, b in observations:
        c = np.r_[col(ids[0]), col(ids[1])]
        info[np.ix_(c, c)] += A
        eta[c] += b
    cov = np.linalg.inv(info)
    mean = cov @ eta
    batch = {v: (mean[col(v)], cov[col(v), col(v)]) for v in variables}
    return win, batch


@pytest.mark.parametrize("leave_last", [False, True])
def test_rts_smoothed_moments_are_the_batch_solution(leave_last):
    """Means and covariances of every variable after the RTS pass equal the batch least-squares
    solution and its inverse information (the smoothed covariance is the marginal, not the
    conditional a variable left the window with)."""
    win, batch = _gaussian_chain(leave_last)
    smoothed = win.smooth()
    if leave_last:                          # still in the window: its filtered moments are final
        r = win.rows(win.ids)
        assert len(win.ids) == 1
        smoothed[win.ids[0]] = (win.mu[r], win.P[np.ix_(r, r)])
    assert set(smoothed) == set(batch)
    for v, (m, c) in batch.items():
        np.testing.assert_allclose(smoothed[v][0], m, rtol=1e-7, atol=1e-9, err_msg=f"mean of {v}")
        np.testing.assert_allclose(smoothed[v][1], c, rtol=1e-7, atol=1e-9, err_msg=f"covariance of {v}")


@pytest.fixture(scope="module")
def sigmas(refined_epoch):
    """EKF-RTS sigmas of the refined epoch, the adjustment's on the same fitted ties, and the
    POS's own (the prior of every correction)."""
    res, g, seen = refined_epoch
    s, fit = res.survey, seen["solver"][0]
    ba = refine_survey(s, fit, g, res.gsd, "ba")
    return res.refinement.std, ba.std, PosBase.from_survey(s).std


def test_ekf_rts_sigmas_are_the_adjustments_within_2x(sigmas):
    ekf, ba, _ = sigmas
    assert ekf.shape == ba.shape and np.isfinite(ekf).all() and (ekf > 0).all()
    ratio = ekf / ba
    assert 0.5 <= ratio.min() and ratio.max() <= 2.0, (ratio.min(), ratio.max())


def test_ekf_rts_sigmas_never_above_the_pos_prior(sigmas):
    ekf, _, prior = sigmas
    excess = ekf / prior
    assert excess.max() <= 1 + 1e-9, f"sigma up to {excess.max():.4f} x the POS prior"


# --- 3. Hemisphere letters -------------------------------------------------------------------

def _dms(value: float) -> tuple[int, int, float]:
    """Degrees, minutes and seconds (to 0.01 s) of ``value`` >= 0."""
    cs = round(value * 360000)
    return cs // 360000, cs % 360000 // 6000, cs % 6000 / 100


SPELLINGS = {
    "decimal": "{v:.6f}{sp}{h}",
    "exiftool": "{d} deg {m}' {s:.2f}\"{sp}{h}",
    "symbols": "{d}°{m}'{s:.2f}\"{sp}{h}",
    "primes": "{d}°{sp}{m}′{sp}{s:.2f}″{sp}{h}",
    "letters": "{d}d{sp}{m}m{sp}{s:.2f}s{sp}{h}",
    "two quotes": "{d}°{m}'{s:.2f}''{sp}{h}",
    "degrees minutes": "{d} deg {m}'{sp}{h}",
}


def _spelled(value: float, letter: str, spelling: str, space: str) -> tuple[str, float]:
    """``value`` (>= 0) written in ``spelling`` with the hemisphere ``letter``, and the signed
    value the text stands for (its rounding included)."""
    d, m, s = _dms(value)
    fmt = SPELLINGS[spelling]
    if spelling == "degrees minutes":
        s = 0.0
    text = fmt.format(v=value, d=d, m=m, s=s, sp=space, h=letter)
    exact = float(f"{value:.6f}") if spelling == "decimal" else d + m / 60 + s / 3600
    return text, -exact if letter.upper() in "SW" else exact


@settings(max_examples=300, deadline=None, derandomize=True)
@given(value=st.floats(0.001, 179.999), letter=st.sampled_from("NSEWnsew"),
       spelling=st.sampled_from(sorted(SPELLINGS)), space=st.sampled_from(["", " ", "  "]))
def test_every_hemisphere_spelling_gives_the_sign(value, letter, spelling, space):
    text, want = _spelled(value, letter, spelling, space)
    assert parse_angle(text) == pytest.approx(want, abs=1e-9), text


@pytest.mark.parametrize("text,want", [
    ("8 deg 17' 39.30\" S", -(8 + 17 / 60 + 39.30 / 3600)),
    ("8 deg 17' 39.30\" s", -(8 + 17 / 60 + 39.30 / 3600)),
    ("115 deg 27' 42.59\" w", -(115 + 27 / 60 + 42.59 / 3600)),
    ("115 deg 27' 42.59\" e", 115 + 27 / 60 + 42.59 / 3600),
    ("29.976072n", 29.976072), ("29.976072 s", -29.976072), ("113.93w", -113.93), ("113.93 E", 113.93),
    ("-29.976072", -29.976072), ("+29.976072", 29.976072), ("-8 deg 17' 39.30\"", -(8 + 17 / 60 + 39.30 / 3600)),
    ("-8°17'39.3\"", -(8 + 17 / 60 + 39.3 / 3600)), ("  -0.5  ", -0.5), ("-0 deg 30'", -0.5),
    ("8d 17m 39.3s", 8 + 17 / 60 + 39.3 / 3600),         # letter style: the s marks the seconds
    ("8d 17m 39.3s s", -(8 + 17 / 60 + 39.3 / 3600)), ("8d17m39.3sS", -(8 + 17 / 60 + 39.3 / 3600)),
    ("-8 deg 17' S", -(8 + 17 / 60)),                    # both say south: still south
])
def test_hemisphere_and_sign_spellings(text, want):
    assert parse_angle(text) == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize("text", [
    "8 deg 17' 39.30 s",      # seconds without their mark: s is South or the seconds' letter
    "8 deg 17' 39.30 S",
    "8°17'39.30s",
    "8 deg 39.3s",            # no minutes: 39.3 seconds, or 8 deg 39.3 min South?
])
def test_ambiguous_seconds_or_south_is_refused_not_guessed(text):
    """A letter that may be the seconds' mark or the hemisphere is refused (the row is skipped
    with a warning naming its column); read as seconds it put a southern flight in the north."""
    with pytest.raises(ValueError):
        parse_angle(text)


@pytest.mark.parametrize("ref,sign", [("N", 1), ("S", -1), ("E", 1), ("W", -1), ("n", 1), ("s", -1),
                                      ("e", 1), ("w", -1), (b"S", -1), (b"W", -1), (b"N", 1), (" S ", -1)])
def test_exif_gps_reference_letters(ref, sign):
    assert gps_degrees((8.0, 17.0, 39.3), ref) == pytest.approx(sign * (8 + 17 / 60 + 39.3 / 3600))


def test_pos_table_with_every_hemisphere_spelling(tmp_path):
    """The sign survives the POS table reader too (a DMS cell quoted, as a CSV writer quotes
    it), whatever the case of the letter."""
    lat, lon = 8 + 17 / 60 + 39.30 / 3600, 115 + 27 / 60 + 42.59 / 3600
    cells = [("8 deg 17' 39.30\" S", "115 deg 27' 42.59\" E", -lat, lon),
             ("8 deg 17' 39.30\" s", "115 deg 27' 42.59\" w", -lat, -lon),
             ("8 deg 17' 39.30\" n", "115 deg 27' 42.59\" W", lat, -lon),
             ("8.294250 s", "115.461831w", -8.29425, -115.461831),
             ("-8.294250", "-115.461831", -8.29425, -115.461831)]
    lines = ["image,latitude,longitude,altitude"]
    for k, (a, b, _, _) in enumerate(cells):
        q = lambda c: '"' + c.replace('"', '""') + '"'  # noqa: E731
        lines.append(f"IMG_{k}.JPG,{q(a)},{q(b)},100.0")
    path = tmp_path / "pos.csv"
    path.write_text("\n".join(lines) + "\n")
    table = read_pos_csv(path)
    for k, (_, _, want_lat, want_lon) in enumerate(cells):
        r = table[f"IMG_{k}.JPG"]
        assert (r.lat, r.lon) == (pytest.approx(want_lat, abs=1e-9), pytest.approx(want_lon, abs=1e-9))


# --- 4. The report's figures are run.json's ----------------------------------------------------

@pytest.fixture(scope="module")
def report_text(pair_run, tmp_path_factory):
    """The change report of the shared small run, built afresh, its pages' text with the
    whitespace of the layout made single spaces; and the run's figures."""
    from pypdf import PdfReader

    from waterway_gui.core.deliver.report import build_report

    out = build_report(pair_run, tmp_path_factory.mktemp("report") / "report.pdf")
    pages = [" ".join(p.extract_text().split()) for p in PdfReader(str(out)).pages]
    run = json.loads((pair_run / "run.json").read_text())
    return pages, run


def _f2(v: float) -> str:
    return f"{v:.2f}"


def test_report_summary_states_run_json_figures(report_text):
    """Region count, changed area and its share of the common coverage (a percentage: 100 x
    area / coverage), on the first page and again above the region table."""
    pages, run = report_text
    f = run["figures"]
    area, cover, n = f["changed_area_m2"], f["common_area_m2"], f["regions"]
    assert n > 0 and 0 < area < cover
    share = 100.0 * area / cover
    want = (f"{n} changed regions, {_f2(area)} m² changed ({_f2(share)} % of the "
            f"{cover:.0f} m² common coverage).")
    text = " ".join(pages)
    assert want in pages[0], (want, pages[0][:600])
    assert text.count(want) == 2
    # no other percentage is printed for the share
    assert re.findall(r"([\d.]+) % of the", text) == [_f2(share)] * 2


def test_report_method_table_states_run_json_figures(report_text):
    pages, run = report_text
    f, text = run["figures"], " ".join(pages)
    grow = f"; regions grown down to {_f2(f['grow_threshold'])}" if f["grow_threshold"] < f["threshold"] else ""
    assert f"Threshold {_f2(f['threshold'])} ({f['threshold_method']}){grow}" in text
    assert f"Minimum region area {run['parameters']['change']['min_area_m2']} m²" in text
    assert f"Ground sampling distance {run['gsd']:.3f} m" in text
    bounds = f["class_bounds"]
    for k, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        assert f"D {lo:.1f} – {hi:.1f}" + (" and above" if k == len(bounds) - 2 else "") in pages[0]


def test_report_accuracy_table_states_run_json_figures(report_text):
    """Seam errors raw, refined and at the check points (median / p95 px), frames of each
    epoch, and the co-registration residual, each as run.json holds it."""
    pages, run = report_text
    f, text = run["figures"], " ".join(pages)

    def pair(key: str, e: str) -> str:
        d = f[f"{e}_seam_{key}"]
        return f"{_f2(d['median_px'])} / {_f2(d['p95_px'])}"

    for key, label in (("raw", "Seam error, raw POS"), ("refined", "Seam error, refined POS"),
                       ("check", "Seam error at check points")):
        assert f"{label} (median / p95 px) {pair(key, 'before')} {pair(key, 'after')}" in text, label
    assert f["before_seam_check"]["count"] > 0 and f["after_seam_check"]["count"] > 0
    assert f"Frames {f['before_frames']} {f['after_frames']}" in text
    assert f"Co-registration residual (px) {_f2(f['coreg_residual_px'])}" in text


def test_report_region_table_has_every_region_of_run_json(report_text, pair_run):
    """As many rows as run.json counts regions, and their areas add up to its changed area: those
    of the reporting minimum area or more listed, the others counted with their total area."""
    import csv

    from waterway_gui.core.deliver.report import REPORT_MIN_AREA_M2

    pages, run = report_text
    rows = list(csv.DictReader(open(pair_run / "changes.csv")))
    assert len(rows) == run["figures"]["regions"]
    assert sum(float(r["area_m2"]) for r in rows) == pytest.approx(run["figures"]["changed_area_m2"], abs=0.01 * len(rows))
    table = next(p for p in pages if "Statistics and changed regions" in p)
    listed = re.findall(r"(?:^| )(\d+) [\d.]+ ([\d.]+) \d{5,}\.\d\d \d{6,}\.\d\d", table)
    big = [r for r in rows if float(r["area_m2"]) >= REPORT_MIN_AREA_M2]
    small = [r for r in rows if r not in big]
    assert sorted(int(i) for i, _ in listed) == sorted(int(r["id"]) for r in big)
    assert {a for _, a in listed} == {r["area_m2"] for r in big}
    if small:
        assert (f"{len(small)} regions below {REPORT_MIN_AREA_M2:g} m² not listed, total "
                f"{sum(float(r['area_m2']) for r in small):.2f} m².") in table


# --- 5. Every figure alike wherever it is shown: CLI summary, run.json, report, GUI panes ------
#
# Each figure is computed once (seams: georef.seams.SeamReport via refine.epoch figures(); check
# points: georef.check.CheckReport.summary; error model: refine.errormodel.model_report; change
# figures: the detect step's ChangeResult; the share of the coverage: change.outputs
# .coverage_share_pct) and stored in run.json; the CLI summary, the report and the GUI panes show
# that one value. These tests read each place as a user sees it.

@pytest.fixture(scope="module")
def cli_text(pair_run) -> str:
    """What ``waterway-inspect run`` printed for the shared small run."""
    return (pair_run.parent / "stdout.txt").read_text()


@pytest.fixture(scope="module")
def gui_text(qapp, pair_run, tmp_path_factory) -> dict:
    """The texts of the GUI's panes with a copy of the shared run opened in the main window: the
    Map quality pane's seams, error model and POS check per epoch, the EKF residual pane's error
    model line per epoch, the Change pane's area, region count and threshold."""
    import shutil

    pytest.importorskip("PySide6")
    from PySide6.QtCore import QEventLoop, QSettings, QTimer

    from waterway_gui.gui.main_window import MainWindow

    tmp = tmp_path_factory.mktemp("gui_figures")
    run = tmp / "run"
    shutil.copytree(pair_run, run)
    w = MainWindow(QSettings(str(tmp / "settings.ini"), QSettings.IniFormat))
    w.resize(1366, 768)
    w.show()
    loop = QEventLoop()
    w.run_loaded.connect(loop.quit)
    QTimer.singleShot(120000, loop.quit)
    assert w.files.open_path(run)
    loop.exec()
    out: dict = {"area": w.change.area.text(), "count": w.change.count.text(),
                 "threshold": w.change.spin.value(), "threshold_decimals": w.change.spin.decimals()}
    for e in ("before", "after"):
        q = w.quality.epochs[e]
        out[e] = {"seams": q.seams.text(), "model": q.model.text(), "repairs": q.repairs.text()}
        w.residuals.set_data(w.data, e)
        out[e]["residual_model"] = w.residuals.model.text()
    for worker in (w.tasks.worker, w.thresholds.worker):
        if worker is not None and worker.isRunning():
            worker.cancel()
            worker.wait(10000)
    w.close()
    w.deleteLater()
    return out


@pytest.fixture(scope="module")
def figures(pair_run) -> dict:
    return json.loads((pair_run / "run.json").read_text())["figures"]


def _cli_line(cli: str, start: str) -> str:
    lines = [ln for ln in cli.splitlines() if ln.startswith(start)]
    assert len(lines) == 1, (start, cli)
    return lines[0]


@pytest.mark.parametrize("epoch", ["before", "after"])
def test_seam_figures_alike_everywhere(epoch, figures, cli_text, report_text, gui_text):
    """Seam error on the fitted ties (raw and refined POS) and at the check points, median and
    p95: the CLI's lines, run.json, the report's accuracy table and the Map quality pane."""
    f, (pages, _) = figures, report_text
    text = " ".join(pages)
    raw, ref, chk = (f[f"{epoch}_seam_{k}"] for k in ("raw", "refined", "check"))
    gsd = f[f"{epoch}_verdict"]["gsd_m"]
    assert _cli_line(cli_text, f"{epoch}: {f[f'{epoch}_frames']} frames, seam error raw") == (
        f"{epoch}: {f[f'{epoch}_frames']} frames, seam error raw median {_f2(raw['median_px'])} px / p95 "
        f"{_f2(raw['p95_px'])} px, refined median {_f2(ref['median_px'])} px / p95 {_f2(ref['p95_px'])} px")
    assert _cli_line(cli_text, f"{epoch}: check points").startswith(
        f"{epoch}: check points (never used by the solver): median {_f2(chk['median_px'])} px, p95 "
        f"{_f2(chk['p95_px'])} px over {chk['count']} points in {chk['pairs']} pairs")
    seams = gui_text[epoch]["seams"]
    for d in (raw, ref, chk):
        for key in ("median_px", "p95_px"):
            assert f"{_f2(d[key])} px ({d[key] * gsd:.2f} m)" in seams, (key, d, seams)
        assert f"<td align='right'>{d['count']}</td>" in seams
    # the report's table holds both epochs in one row; each epoch's pair is in it
    for d in (raw, ref, chk):
        assert f"{_f2(d['median_px'])} / {_f2(d['p95_px'])}" in text


@pytest.mark.parametrize("epoch", ["before", "after"])
def test_error_model_alike_everywhere(epoch, figures, cli_text, report_text, gui_text):
    """The error model estimated from the ties (yaw, tilt and height noise, tie noise, the
    ground against the take-off point and its slope, chi-square / dof): CLI, run.json, report,
    both panes."""
    em = figures[f"{epoch}_error_model"]
    est, ass, ratio, gt = em["estimated"], em["assumed"], em["chi2"]["ratio"], em["ground_tilt"]
    pm = f"{gt['percent']:.2f} ± {gt['sigma_percent']:.2f}"
    slope = (f", sloping {pm} % up towards {gt['uphill_deg']:.0f}°" if gt["applied"]
             else f", level (a slope of {pm} % not seen)")
    assert _cli_line(cli_text, f"{epoch}: error model") == (
        f"{epoch}: error model from the ties ({em['rounds']} rounds): yaw {est['noise_yaw_deg']:.2f}°, tilt "
        f"{est['noise_tilt_deg']:.2f}°, height {est['noise_v_m']:.2f} m per exposure, ties {est['tie_px']:.2f} px; "
        f"ground {em['ground_offset_m']:+.2f} m against the take-off point{slope}; chi2/dof {ratio:.2f}")
    text = " ".join(report_text[0])
    rows = (("noise_yaw_deg", "°"), ("noise_tilt_deg", "°"), ("noise_v_m", " m"), ("tie_px", " px"))
    model, line = gui_text[epoch]["model"], gui_text[epoch]["residual_model"]
    for key, unit in rows:
        assert f"{est[key]:.2f} / {ass[key]:.2f}{unit}" in text, key
        assert f"<td align='right'>{est[key]:.2f}{unit}</td><td align='right'>{ass[key]:.2f}{unit}</td>" in model
        assert f"{est[key]:.2f}{unit} ({ass[key]:.2f})" in line, (key, line)
    assert f"{em['ground_offset_m']:+.2f}" in text
    assert f"ground against the take-off point: {em['ground_offset_m']:+.2f} m" in model
    assert f"({pm})" in text if not gt["applied"] else f"{pm}, {gt['uphill_deg']:.0f}°" in text
    assert (f"ground slope: {pm} %, up towards {gt['uphill_deg']:.0f}° (grid)" if gt["applied"]
            else f"ground level: a slope of {pm} % not seen") in model
    assert f"χ²/dof {ratio:.2f}" in model and line.endswith(f"; χ²/dof {ratio:.2f}")
    assert f"chi-square / dof {_f2(figures['before_error_model']['chi2']['ratio'])} " \
           f"{_f2(figures['after_error_model']['chi2']['ratio'])}" in text


def test_change_figures_alike_everywhere(figures, cli_text, report_text, gui_text):
    """Threshold, region count, changed area, its share of the common coverage and the
    co-registration: CLI, run.json, report, Change pane."""
    from waterway_gui.core.change.outputs import coverage_share_pct

    f, text = figures, " ".join(report_text[0])
    area, n, t = f["changed_area_m2"], f["regions"], f["threshold"]
    share = coverage_share_pct(area, f["common_area_m2"])
    assert share == pytest.approx(100.0 * area / f["common_area_m2"]) and 0 < share < 100
    sx, sy = f["coreg_shift_px"]
    assert _cli_line(cli_text, "co-registration shift") == (
        f"co-registration shift {sx:+.2f},{sy:+.2f} px, residual {_f2(f['coreg_residual_px'])} px; threshold "
        f"{_f2(t)} ({f['threshold_method']}); {n} changed regions, {area:.1f} m2")
    assert f"{n} changed regions, {_f2(area)} m² changed ({_f2(share)} % of the" in text
    assert f"Threshold {_f2(t)} ({f['threshold_method']})" in text
    assert gui_text["area"] == f"{area:,.1f} m² ({_f2(share)} % of the common coverage)"
    assert gui_text["count"] == str(n)
    assert gui_text["threshold"] == pytest.approx(t, abs=0.5 * 10 ** -gui_text["threshold_decimals"])


@pytest.mark.parametrize("epoch", ["before", "after"])
def test_pos_repairs_alike_everywhere(epoch, figures, cli_text, gui_text):
    reps = figures[f"{epoch}_repairs"]
    fixed = [r for r in reps if r.get("kind", "repair") == "repair"]
    suspects = [r for r in reps if r.get("kind") == "suspect"]
    assert _cli_line(cli_text, f"{epoch}: {len(reps)} POS repair(s)")
    assert f"{len(fixed)} repair(s), {len(suspects)} suspect(s)" in gui_text[epoch]["repairs"]


def test_share_of_the_coverage_is_a_percentage():
    from waterway_gui.core.change.outputs import coverage_share_pct

    assert coverage_share_pct(85.0, 100.0) == pytest.approx(85.0)
    assert coverage_share_pct(1.0, 400.0) == pytest.approx(0.25)
    assert coverage_share_pct(5.0, 0.0) is None and coverage_share_pct(5.0, None) is None
