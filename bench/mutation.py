"""Mutation testing of the modules that compute reported figures and geometry (issue 42).

Runs mutmut (the ``mutation`` extra: ``pip install '.[mutation]'``) on a chosen list of modules
with the fast tests that guard each, in a copy of the project (mutmut writes its ``mutants/``
folder beside the code it mutates; the work tree is left alone), and prints every surviving
mutant and the survival rate per module:

    python bench/mutation.py waterway_gui/core/change/thresholds.py
    python bench/mutation.py --list                      # the configured modules and their tests
    python bench/mutation.py --all --budget 3600         # every configured module
    python bench/mutation.py --issue                     # the four hand-made bugs of issue 42

The modules are ``only_mutate`` of ``[tool.mutmut]`` in pyproject.toml; the tests of each are
``MODULE_TESTS`` below (fast ones: each mutant runs only the selected tests that execute the
mutated function). Survival rate = (survived + no test reaches it) / mutants tried; timeouts
and crashes count as killed. ``--budget`` bounds the run's wall time; a run cut short reports
the mutants it got to. Not run by CI (minutes to hours).
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The fast tests that guard each module (globs over only_mutate's entries; the first match wins).
MODULE_TESTS: dict[str, list[str]] = {
    "waterway_gui/core/survey/pos.py": [
        "tests/test_pos_csv.py", "tests/test_fuzz_parsers.py::test_read_pos_csv_returns_or_raises_pos_error",
        "tests/test_figures.py::test_every_hemisphere_spelling_gives_the_sign",
        "tests/test_figures.py::test_hemisphere_and_sign_spellings",
        "tests/test_figures.py::test_ambiguous_seconds_or_south_is_refused_not_guessed",
        "tests/test_figures.py::test_pos_table_with_every_hemisphere_spelling"],
    "waterway_gui/core/survey/pose.py": ["tests/test_conventions.py", "tests/test_pos_csv.py"],
    "waterway_gui/core/survey/metadata.py": ["tests/test_metadata.py", "tests/test_fuzz_parsers.py",
                                             "tests/test_figures.py::test_exif_gps_reference_letters"],
    "waterway_gui/core/survey/*": ["tests/test_metadata.py", "tests/test_camera_source.py",
                                   "tests/test_conventions.py", "tests/test_pos_csv.py"],
    "waterway_gui/core/change/thresholds.py": ["tests/test_thresholds.py", "tests/test_change.py",
                                               "tests/test_change_methods.py"],
    "waterway_gui/core/change/regions.py": ["tests/test_regions.py", "tests/test_levels.py",
                                            "tests/test_change.py"],
    "waterway_gui/core/change/levels.py": ["tests/test_levels.py", "tests/test_regions.py"],
    # Moved out of regions.py and levels.py (the region shapes, the threshold index's canvas).
    "waterway_gui/core/change/shapes.py": ["tests/test_regions.py", "tests/test_levels.py"],
    "waterway_gui/core/change/canvas.py": ["tests/test_levels.py"],
    "waterway_gui/core/georef/check.py": ["tests/test_check.py", "tests/test_figures.py::test_solver_never_receives_a_held_out_tie"],
    # Ties synthesised from a block's true geometry (no images): seconds per mutant.
    "waterway_gui/core/refine/ekf.py": ["tests/test_refine_mutants.py",
                                        "tests/test_figures.py::test_rts_smoothed_moments_are_the_batch_solution"],
    "waterway_gui/core/refine/errormodel.py": ["tests/test_refine_mutants.py"],
    "waterway_gui/core/refine/model.py": ["tests/test_refine_mutants.py"],
    "waterway_gui/core/refine/ba.py": ["tests/test_refine_mutants.py"],
    # The epoch's images replaced by ties from its true geometry: under a second per mutant.
    "waterway_gui/core/refine/epoch.py": ["tests/test_epoch.py"],
    # Frame features from the true geometry instead of the images' (no SIFT): seconds per mutant.
    "waterway_gui/core/refine/robust.py": ["tests/test_robust_mutants.py"],
    "waterway_gui/core/refine/*": ["tests/test_refine.py", "tests/test_check.py", "tests/test_figures.py"],
    "waterway_gui/core/deliver/report*.py": ["tests/test_report.py", "tests/test_figures.py"],
}

# The four bugs of issue 42 that no test caught: (file, the text, the text with the bug).
ISSUE_MUTATIONS = [
    ("the solver is given the held-out ties", "waterway_gui/core/refine/epoch.py",
     "ref = refine_survey(s, fit, ground,", "ref = refine_survey(s, ties, ground,"),
    ("the RTS smoothed covariance is the conditional one", "waterway_gui/core/refine/ekf.py",
     "p_vv = p_cond + p_v[:, r] @ G.T", "p_vv = p_cond"),
    ("a lower-case hemisphere letter keeps its angle positive", "waterway_gui/core/survey/pos.py",
     'hemi.upper() in "SW"', 'hemi in "SW"'),
    ("the report's share of the coverage without its x100", "waterway_gui/core/change/outputs.py",
     "return 100.0 * float(changed_area_m2)", "return float(changed_area_m2)"),
]

KILLED = {"killed", "timeout", "segfault", "suspicious", "caught by type check"}
SURVIVED = {"survived", "no tests"}


def copy_project(source: Path, dest: Path) -> None:
    """The package, the tests and pyproject.toml of ``source`` (no caches)."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", "mutants")
    for name in ("waterway_gui", "tests"):
        shutil.copytree(source / name, dest / name, ignore=ignore)
    shutil.copy2(source / "pyproject.toml", dest / "pyproject.toml")


def configured(pyproject: Path) -> dict:
    return tomllib.loads(pyproject.read_text())["tool"]["mutmut"]


def tests_for(module: str) -> list[str]:
    for pattern, tests in MODULE_TESTS.items():
        if fnmatch.fnmatch(module, pattern):
            return tests
    raise SystemExit(f"no tests listed for {module} in MODULE_TESTS ({__file__})")


def _toml_list(values: list[str]) -> str:
    return "[" + ", ".join('"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"' for v in values) + "]"


def write_config(work: Path, modules: list[str], tests: list[str]) -> None:
    """The copy's [tool.mutmut]: only ``modules`` mutated, only ``tests`` run."""
    text = (work / "pyproject.toml").read_text()
    head, sep, rest = text.partition("[tool.mutmut]")
    if not sep:
        raise SystemExit("pyproject.toml has no [tool.mutmut] table")
    nxt = re.search(r"^\[", rest, flags=re.M)
    table, tail = (rest[:nxt.start()], rest[nxt.start():]) if nxt else (rest, "")
    table = re.sub(r"^(only_mutate|pytest_add_cli_args_test_selection)\s*=\s*\[.*?\]\s*$", "", table,
                   flags=re.M | re.S)
    table = table.rstrip() + (f"\nonly_mutate = {_toml_list(modules)}\n"
                              f"pytest_add_cli_args_test_selection = {_toml_list(tests)}\n\n")
    (work / "pyproject.toml").write_text(head + sep + table + tail)
    configured(work / "pyproject.toml")  # parses


def mutmut(work: Path, *args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(work), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.Popen([sys.executable, "-m", "mutmut", *args], cwd=work, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            out, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
        print(f"  budget reached: mutmut stopped after {timeout:.0f} s; reporting the mutants tried")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, "")


def module_of(mutant: str, modules: list[str]) -> str:
    dotted = {m[:-3].replace("/", ".") if m.endswith(".py") else m: m for m in modules}
    best = max((d for d in dotted if mutant.startswith(d + ".")), key=len, default=None)
    return dotted[best] if best else mutant.rsplit(".", 1)[0]


def diff_of(work: Path, mutant: str) -> str:
    shown = mutmut(work, "show", mutant).stdout
    changed = [ln for ln in shown.splitlines() if ln[:1] in "+-" and not ln.startswith(("+++", "---"))]
    return " | ".join(ln.strip() if ln[0] == " " else ln[0] + " " + ln[1:].strip() for ln in changed)


def report(work: Path, modules: list[str], show: bool) -> dict[str, Counter]:
    out = mutmut(work, "results", "--all", "true").stdout
    status: dict[str, str] = {}
    for line in out.splitlines():
        m = re.match(r"\s+(\S+): (.+)$", line)
        if m:
            status[m.group(1)] = m.group(2).strip()
    per: dict[str, Counter] = defaultdict(Counter)
    survivors: dict[str, list[str]] = defaultdict(list)
    for name, st in status.items():
        if st == "not checked":
            continue
        mod = module_of(name, modules)
        per[mod][st] += 1
        if st in SURVIVED:
            survivors[mod].append(name)
    for mod in sorted(per):
        print(f"\n{mod}: survivors")
        for name in sorted(survivors[mod], key=_natural):
            st = status[name]
            print(f"  {name}{' (no test reaches it)' if st == 'no tests' else ''}")
            if show:
                print(f"      {diff_of(work, name)}")
    print("\nmodule                                         mutants  killed  survived  no tests  survival")
    for mod in sorted(per):
        c = per[mod]
        tried = sum(c.values())
        killed = sum(v for k, v in c.items() if k in KILLED)
        surv = c["survived"] + c["no tests"]
        print(f"{mod:46s} {tried:8d} {killed:7d} {c['survived']:9d} {c['no tests']:9d} "
              f"{100.0 * surv / max(tried, 1):8.1f} %")
    return per


def _natural(name: str):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def run_mutmut(args) -> int:
    cfg = configured(ROOT / "pyproject.toml")
    known = list(cfg.get("only_mutate", []))
    if args.list:
        for m in known:
            print(f"{m}\n    {' '.join(tests_for(m))}")
        return 0
    modules = known if args.all else args.modules
    if not modules:
        raise SystemExit("name the modules to mutate (or --all, --list, --issue)")
    for m in modules:
        if not any(fnmatch.fnmatch(m, k) or m == k for k in known):
            raise SystemExit(f"{m} is not among [tool.mutmut] only_mutate in pyproject.toml: {known}")
    tests = args.tests or sorted({t for m in modules for t in tests_for(m)})
    work = Path(args.workdir) if args.workdir else Path(tempfile.mkdtemp(prefix="wwi-mutation-"))
    work.mkdir(parents=True, exist_ok=True)
    if not (work / "pyproject.toml").exists():
        copy_project(Path(args.source).resolve(), work)
    write_config(work, modules, tests)
    print(f"mutating {', '.join(modules)} in {work}\n  tests: {' '.join(tests)}")
    t0 = time.monotonic()
    run = mutmut(work, "run", "--max-children", str(args.max_children), timeout=args.budget)
    tail = [ln for ln in re.split(r"[\r\n]", run.stdout) if ln.strip()]
    if run.returncode not in (0, None, -signal.SIGTERM) and "Running mutation testing" not in run.stdout:
        print("\n".join(tail[-40:]))
        raise SystemExit(f"mutmut failed (exit {run.returncode}); its work folder: {work}")
    print(f"  mutmut ran {time.monotonic() - t0:.0f} s" + (f"; {tail[-1].strip()}" if tail else ""))
    report(work, modules, show=not args.no_diff)
    print(f"\nwork folder (mutmut show NAME / mutmut browse there): {work}")
    if not args.keep and not args.workdir:
        shutil.rmtree(work, ignore_errors=True)
        print("  (removed; --keep keeps it)")
    return 0


def run_issue(args) -> int:
    """Each hand-made bug of issue 42 in a copy of the package, tests/test_figures.py run on it."""
    work = Path(tempfile.mkdtemp(prefix="wwi-issue42-"))
    try:
        copy_project(Path(args.source).resolve(), work)
        env = dict(os.environ, PYTHONPATH=str(work), PYTHONDONTWRITEBYTECODE="1")
        cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:xdist", "-p", "no:cacheprovider",
               "-o", "addopts=", "-W", "ignore::PendingDeprecationWarning", "tests/test_figures.py"]

        def figures() -> subprocess.CompletedProcess:
            return subprocess.run(cmd, cwd=work, env=env, text=True, capture_output=True)

        base = figures()
        if base.returncode != 0:
            print(base.stdout[-3000:])
            raise SystemExit("tests/test_figures.py fails on the unmutated copy: nothing to compare with")
        caught = 0
        for what, rel, old, new in ISSUE_MUTATIONS:
            path = work / rel
            text = path.read_text()
            if text.count(old) != 1:
                print(f"?  {what}: cannot apply ({old!r} found {text.count(old)} times in {rel})")
                continue
            path.write_text(text.replace(old, new))
            t0 = time.monotonic()
            res = figures()
            path.write_text(text)
            failed = [ln.split(" ", 1)[1].split(" - ")[0] for ln in res.stdout.splitlines()
                      if ln.startswith("FAILED ")]
            ok = res.returncode == 1 and failed
            caught += bool(ok)
            print(f"{'caught  ' if ok else 'SURVIVED'} {what} ({rel}; {time.monotonic() - t0:.0f} s)"
                  + (f": {', '.join(failed)}" if ok else f": pytest exit {res.returncode}"))
        print(f"{caught} of {len(ISSUE_MUTATIONS)} caught")
        return 0 if caught == len(ISSUE_MUTATIONS) else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("modules", nargs="*", help="paths of the modules to mutate (as in only_mutate)")
    p.add_argument("--all", action="store_true", help="every module of [tool.mutmut] only_mutate")
    p.add_argument("--list", action="store_true", help="the configured modules and their tests")
    p.add_argument("--issue", action="store_true", help="the four hand-made bugs of issue 42, one at a time")
    p.add_argument("--tests", nargs="+", help="pytest selection instead of MODULE_TESTS")
    p.add_argument("--source", default=str(ROOT), help="project folder to copy (default: this work tree)")
    p.add_argument("--workdir", help="mutmut's folder (kept; a second run there reuses its results)")
    p.add_argument("--keep", action="store_true", help="keep the temporary work folder")
    p.add_argument("--max-children", type=int, default=2, help="mutants tested at once (default 2)")
    p.add_argument("--budget", type=float, default=1200.0, help="wall-time limit in seconds (default 1200)")
    p.add_argument("--no-diff", action="store_true", help="list survivors without their diffs")
    args = p.parse_args(argv)
    return run_issue(args) if args.issue else run_mutmut(args)


if __name__ == "__main__":
    sys.exit(main())
