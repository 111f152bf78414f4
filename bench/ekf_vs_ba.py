"""EKF-RTS against the batch bundle adjustment on figures the solvers never fit (issue #16).

Per case: the check seam error on the 20 % of each pair's ties held out of the refinement
(``check.split_ties``; the same points for every solver); the block shape error of the camera
centres against the simulator's truth (residual after the best 2D similarity, as in
``bench/refine_pose_error.py``); the same for the frames' footprints (a 3 x 3 grid of image
points per frame cast on the ground, against where the true poses put them: what the DOM
shows); optionally the DOM's shape and local (seam) error against the true orthophoto
(``evaluate.dom_geometry_error``, ``--dom``); and the wall time. Ratios are EKF / BA.

Cases: simulated surveys (3 strips x 10 frames, 792x593 px, seed 11) at 10, 5 and 20 % overlap,
a reach that is half water, terrain refined on the DEM (after epoch), a survey rendered from real
DSIFN imagery (5 strips x 7 frames), the real Mavic Mini frames (check points only: no truth)
when the real data folder is there, and ties synthesised from the true geometry (0.3 px noise,
as ``bench/refine_scaling.py``) for 30 and 520 frames.

Usage: python bench/ekf_vs_ba.py [CASE ...] [--ekf] [--dom] [--cache DIR]
  --ekf   add the forward filter alone (method "ekf")
  --dom   build each solution's DOM and measure it against the true orthophoto
  --indep add both solvers with independent per-exposure POS priors (no flight-wide bias: the
          model before this version; "-indep" rows, compared with the BA of the same model)
  --cache keep simulated surveys and their ties in DIR between runs
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from waterway_gui.core.georef.blocks import image_loader, make_ground, survey_ties
from waterway_gui.core.georef.check import check_block, split_ties
from waterway_gui.core.georef.footprint import default_gsd
from waterway_gui.core.georef.matching import TiePair, load_ties, save_ties
from waterway_gui.core.refine.ba import bundle_adjust
from waterway_gui.core.refine.ekf import EkfSettings, ekf_refine
from waterway_gui.core.refine.model import PosBase, TieGeometry
from waterway_gui.core.refine.robust import check_and_repair
from waterway_gui.core.refine.run import fit_similarity, gnss_datum
from waterway_gui.core.sim.simulate import SimConfig, simulate
from waterway_gui.core.survey.pose import Pose
from waterway_gui.core.survey.reader import read_survey

REAL = Path(os.environ.get("WATERWAY_REAL_DATA", "/work/shared/data/real"))
SIM = dict(n_strips=3, frames_per_strip=10, scale=0.15, seed=11)
CASES: dict[str, dict] = {
    "10 %": {"sim": {}},
    "5 %": {"sim": {"overlap_forward": 0.05, "overlap_side": 0.05}},
    "20 %": {"sim": {"overlap_forward": 0.2, "overlap_side": 0.2}},
    "half water": {"sim": {"river_fraction": 0.5}},
    "terrain + DEM": {"sim": {"terrain": True}, "dem": True, "epoch": "after"},
    "terrain + DEM before": {"sim": {"terrain": True}, "dem": True, "epoch": "before"},
    "real imagery": {"sim": {"texture": "dsifn", "texture_dir": str(REAL), "n_strips": 5,
                             "frames_per_strip": 7}, "needs": REAL / "change_pairs_dsifn"},
    "real Mavic Mini": {"real": REAL / "dji_mavic_mini_ilkeston", "needs": REAL / "dji_mavic_mini_ilkeston"},
    "synthetic 30": {"synthetic": (3, 10)},
    "synthetic 520": {"synthetic": (10, 52)},
}


@dataclass
class Block:
    """What a solver gets (POS, ties, ground) and what it is judged by (truth, check points)."""

    base: PosBase
    fit: TieGeometry
    held: list[TiePair]
    camera: object
    ground: object
    gsd: float
    times: np.ndarray
    true_en: np.ndarray
    names: list[str]
    true_poses: list[Pose] = field(default_factory=list)
    true_ground: object = None
    images: list[Path] = field(default_factory=list)
    epsg: int = 0
    truth_ortho: Path | None = None


def _times(survey) -> np.ndarray:
    """Exposure times (s) as ``refine_survey`` gives them to the filter."""
    t0 = survey.exposures[0].time
    return np.array([(x.time - t0).total_seconds() if x.time and t0 else 10.0 * k
                     for k, x in enumerate(survey.exposures)])


def simulated_block(spec: dict, cache: Path) -> Block:
    """A simulated survey (rendered once into ``cache``), its ties, check points and truth."""
    cfg = SimConfig(**{**SIM, **spec["sim"]})
    epoch = spec.get("epoch", "before")
    if not (cache / "truth" / f"{epoch}_poses.json").exists():
        simulate(cache, cfg)
    s = read_survey(cache / epoch)
    dem = cache / "truth" / "dem.tif" if spec.get("dem") else None
    g = make_ground(s, dem=dem)
    poses = s.poses()
    ties = _cached_ties(s, poses, g, cache / f"{epoch}_ties.npz")
    fit, held = split_ties(ties)
    truth = {t["recorded"]["image"]: t["true"] for t in
             json.loads((cache / "truth" / f"{epoch}_poses.json").read_text())}
    base = PosBase.from_survey(s)
    true_en = np.array([[truth[x.name]["e"], truth[x.name]["n"]] for x in s.exposures])
    true_poses = [Pose.from_dji(*(truth[x.name][c] for c in ("e", "n", "z", "yaw", "pitch", "roll")),
                                base.gamma[k]) for k, x in enumerate(s.exposures)]
    true_ground = make_ground(s, ground_z=cfg.ground_z, dem=dem)
    return Block(base, TieGeometry(fit, s.camera), held, s.camera, g, default_gsd(poses, s.camera, g),
                 _times(s), true_en, s.names, true_poses, true_ground, [x.path for x in s.exposures],
                 s.crs.epsg, cache / "truth" / f"{epoch}_ortho.tif")


def real_block(folder: Path, cache: Path) -> Block:
    """Real frames (no truth: check points only), after the robust POS stage."""
    s = read_survey(folder)
    g = make_ground(s)
    s, _, _ = check_and_repair(s, image_loader(s), g)
    poses = s.poses()
    ties = _cached_ties(s, poses, g, cache / "ties.npz")
    fit, held = split_ties(ties)
    return Block(PosBase.from_survey(s), TieGeometry(fit, s.camera), held, s.camera, g,
                 default_gsd(poses, s.camera, g), _times(s), np.zeros((0, 2)), s.names)


def synthetic_block(n_strips: int, per_strip: int, seed: int = 0) -> Block:
    """Ties synthesised from the true geometry of a simulated serpentine flight, by
    ``bench/refine_scaling.py``'s generator."""
    from refine_scaling import synthetic

    base, ties, cam, ground, _, times, true = synthetic(n_strips, per_strip, seed)
    n = len(true)
    fit, held = split_ties(ties)
    return Block(base, TieGeometry(fit, cam), held, cam, ground, 100 / cam.fx, times,
                 np.array([p.C[:2] for p in true]), [f"{k:04d}" for k in range(n)], true, ground)


def _cached_ties(survey, poses, ground, path: Path) -> list[TiePair]:
    """The survey's ties, matched once and kept in ``path`` for later runs of the bench."""
    if path.exists():
        return load_ties(path)
    ties = survey_ties(survey, poses, ground)
    save_ties(path, ties)
    return ties


def solve(block: Block, method: str) -> tuple[np.ndarray, float, dict]:
    """Corrections (GNSS datum, as ``refine_survey`` gives them), wall time and solver figures
    (``info["ground"]``: the ground solved on, the plane with the slope the filter found)."""
    b = block
    t0 = time.perf_counter()
    info: dict = {}
    default = EkfSettings()
    bias = (0.0, 0.0) if method.endswith("-indep") else (default.bias_pos, default.bias_att)
    method = method.removesuffix("-indep")
    if method == "ba":
        X, _, info, _ = bundle_adjust(b.base, b.fit, b.ground, 0.5 * b.gsd, bias=bias)
    else:
        X, _, _ = ekf_refine(b.base, b.fit, b.ground, b.gsd, b.times, smooth=method == "ekf-rts",
                             settings=EkfSettings(bias_pos=bias[0], bias_att=bias[1]), stats=info)
    info.setdefault("ground", b.ground)
    X, _ = gnss_datum(b.base, X, info["ground"])
    return X, time.perf_counter() - t0, info


def _shape(points: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Distances (n,) left between ``points`` and ``truth`` (n, 2) after the best 2D similarity."""
    rot, scale, _ = fit_similarity(points, truth)
    return np.hypot(*(scale * (points - points.mean(0)) @ rot.T - (truth - truth.mean(0))).T)


def ground_grid(poses: list[Pose], camera, ground) -> np.ndarray:
    """Ground points (N * 9, 2) of a 3 x 3 grid of image points (10 % from the edges) per frame."""
    u, v = np.meshgrid([0.1, 0.5, 0.9], [0.1, 0.5, 0.9])
    u, v = u.ravel() * camera.width, v.ravel() * camera.height
    return np.vstack([ground.intersect(p, p.rays(camera, u, v))[:, :2] for p in poses])


def figures(block: Block, X: np.ndarray, dom_dir: Path | None = None, ground=None) -> dict:
    """Check seam error (px), camera-centre shape error (m), footprint shape error (px: the
    frames' image grid on the ground against where the true poses put it, on the true ground)
    and, with ``dom_dir``, the DOM's error against the true orthophoto; all on ``ground``, the
    one the solution was solved on (default the block's)."""
    b = block
    ground = ground or b.ground
    poses = b.base.poses(X)
    chk = check_block(b.held, poses, b.camera, ground, b.gsd, b.names)
    out = {"check_med": chk.median_px, "check_p95": chk.p95_px}
    if b.true_poses:
        d = _shape(np.array([p.C[:2] for p in poses]), b.true_en)
        # The refined poses live on the refinement's ground model, the true ones on the true
        # ground: both grids are cast on the ground each was made for.
        f = _shape(ground_grid(poses, b.camera, ground),
                   ground_grid(b.true_poses, b.camera, b.true_ground)) / b.gsd
        out.update(shape_rms=float(np.sqrt(np.mean(d ** 2))), shape_p95=float(np.percentile(d, 95)),
                   foot_rms=float(np.sqrt(np.mean(f ** 2))), foot_p95=float(np.percentile(f, 95)))
    if dom_dir is not None and b.images and b.truth_ortho is not None:
        from waterway_gui.core.ortho.mosaic import MosaicOptions, build_mosaic
        from waterway_gui.core.sim.evaluate import dom_geometry_error

        path = dom_dir / f"dom_{time.perf_counter_ns()}.tif"
        build_mosaic(b.images, poses, b.camera, ground, b.epsg, path, MosaicOptions(gsd=b.gsd))
        err = dom_geometry_error(path, b.truth_ortho)
        out["dom_shape_p95"], out["dom_local_p95"] = err["shape"]["p95"], err["local"]["p95"]
    return out


def _fmt(v: float | None, digits: int = 2) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _pair(f: dict, a: str, b: str, digits: int = 2) -> str:
    return f"{_fmt(f.get(a), digits)} / {_fmt(f.get(b), digits)}"


def _ratio(e: dict, b: dict, key: str) -> str:
    x, y = e.get(key), b.get(key)
    return _fmt(x / y) if x is not None and y else "n/a"


def load_block(name: str, cache_root: Path) -> Block:
    """The solvers' input and the truth of a case (simulated into ``cache_root``)."""
    spec = CASES[name]
    if "synthetic" in spec:
        return synthetic_block(*spec["synthetic"])
    folder = cache_root / name.replace(" ", "_").replace("%", "pc").replace("+", "")
    folder.mkdir(parents=True, exist_ok=True)
    return real_block(spec["real"], folder) if "real" in spec else simulated_block(spec, folder)


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("cases", nargs="*", help="cases (default all): " + ", ".join(CASES).replace("%", "%%"))
    ap.add_argument("--ekf", action="store_true", help='add the forward filter alone (method "ekf")')
    ap.add_argument("--dom", action="store_true", help="measure each solution's DOM against the truth")
    ap.add_argument("--indep", action="store_true", help="add both solvers without the flight-wide POS bias")
    ap.add_argument("--cache", type=Path, help="keep simulated surveys and their ties here")
    args = ap.parse_args(argv)
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {unknown}")
    filters = ["ekf-rts"] + (["ekf"] if args.ekf else [])
    cols = ["check med / p95 px", "shape RMS / p95 m", "footprint RMS / p95 px", "s"]
    cols += ["DOM shape / local p95 px"] if args.dom else []
    head = (["case", "filter"] + [f"EKF {c}" for c in cols] + [f"BA {c}" for c in cols] +
            ["EKF/BA check med", "EKF/BA check p95", "EKF/BA shape RMS", "EKF/BA footprint RMS"])
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases or list(CASES):
            spec = CASES[name]
            if "needs" in spec and not Path(spec["needs"]).is_dir():
                print(f"| {name} | skipped: {spec['needs']} not found |")
                continue
            block = load_block(name, args.cache or Path(tmp))
            dom_dir = Path(tmp) if args.dom else None
            runs = [("ba", f) for f in filters] + ([("ba-indep", "ekf-rts-indep")] if args.indep else [])
            base_figs: dict[str, tuple] = {}
            for ba, f in runs:
                if ba not in base_figs:
                    Xb, tb, ib = solve(block, ba)
                    base_figs[ba] = (figures(block, Xb, dom_dir, ib["ground"]), tb)
                fb, tb = base_figs[ba]
                Xe, te, info = solve(block, f)
                fe = figures(block, Xe, dom_dir, info["ground"])
                cells = [name, f"{f} ({info.get('sweeps', '?')} sweeps)"]
                for fig, t in ((fe, te), (fb, tb)):
                    cells += [_pair(fig, "check_med", "check_p95"), _pair(fig, "shape_rms", "shape_p95", 3),
                              _pair(fig, "foot_rms", "foot_p95"), f"{t:.1f}"]
                    cells += [_pair(fig, "dom_shape_p95", "dom_local_p95")] if args.dom else []
                cells += [_ratio(fe, fb, k) for k in ("check_med", "check_p95", "shape_rms", "foot_rms")]
                print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
