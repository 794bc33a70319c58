"""Wall time and peak memory of a clean build of coopid's compiled engine (and, optionally, of an
earlier coopid's kernels, measured in the same run).

Each build runs in a child process with an empty cache folder (``$COOPID_NATIVE_CACHE``), as on a
fresh machine; this script samples the resident memory of the child's whole process tree (the
compilers it starts, summed: the build runs ``$COOPID_BUILD_JOBS`` of them at once) every 20 ms
from ``/proc`` and prints the wall time, the peak of that sum, and each translation unit's compile
time (the build's own log is not needed: the units are compiled one by one afterwards, with the
same flags, for that table).

``--baseline REV`` also builds the compiled kernels of commit REV (by default ``99cedb2``, the last
coopid with two: the simulation engine and the planar rollout kernel, compiled one after the other),
exported from git as in ``kernel_ab.py``, and prints the ratio of the two builds (about 5 minutes).

Run: ``python benchmarks/build_time.py [--baseline 99cedb2] [--units]`` (Linux: reads ``/proc``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(TOP / "benchmarks"))


def _tree_rss(pid: int) -> int:
    """Resident memory [bytes] of process ``pid`` and all its descendants."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
            rss[int(entry)] = int(fields[21]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, IndexError, ValueError):
            continue
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo += children.get(p, [])
    return total


def measure(code: str, env: dict[str, str]) -> tuple[float, float]:
    """Wall time [s] and peak tree memory [GB] of ``python -c code``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", code], env=env)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _tree_rss(proc.pid))
        time.sleep(0.02)
    if proc.returncode != 0:
        sys.exit(f"the build failed (exit {proc.returncode})")
    return time.perf_counter() - t0, peak / 1e9


def unit_times() -> list[tuple[str, float, float, bool]]:
    """Each translation unit of the engine compiled alone with the build's flags: name, time [s],
    peak memory [GB], and whether the build counts it heavy (one at a time)."""
    from coopid.engine import KERNEL
    from coopid.engine.builder import compiler

    recipe, (cxx, _) = KERNEL.recipe(), compiler()
    flags = [*recipe.options, *(f"-D{d}" for d in recipe.defines), *(f"-I{d}" for d in recipe.include_dirs)]
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for src in recipe.sources:
            cmd = [cxx, *flags, "-c", str(src), "-o", str(Path(tmp) / "unit.o")]
            t, peak = measure(f"import subprocess; subprocess.run({cmd!r}, check=True)", dict(os.environ))
            out.append((src.name, t, peak, src in recipe.heavy))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", nargs="?", const="99cedb2", default=None,
                        help="also build the kernels of this commit (99cedb2)")
    parser.add_argument("--units", action="store_true", help="also time each translation unit alone")
    args = parser.parse_args()
    jobs = os.environ.get("COOPID_BUILD_JOBS", str(min(2, os.cpu_count() or 1)))
    with tempfile.TemporaryDirectory(prefix="coopid-build-") as tmp:
        env = {**os.environ, "COOPID_NATIVE_CACHE": str(Path(tmp) / "new"), "COOPID_BUILD_JOBS": jobs}
        wall, peak = measure("from coopid.engine import KERNEL; KERNEL.build()", env)
        print(f"coopid engine, clean build, {jobs} compilers at once, {os.cpu_count()} CPUs: "
              f"{wall:.1f} s, peak memory {peak:.2f} GB")
        if args.baseline:
            from kernel_ab import export_baseline

            export_baseline(args.baseline, Path(tmp))
            env = {**env, "COOPID_NATIVE_CACHE": str(Path(tmp) / "old"),
                   "PYTHONPATH": os.pathsep.join([str(Path(tmp) / "src"), os.environ.get("PYTHONPATH", "")])}
            code = ("from coopid_baseline.engine import KERNEL as E; from coopid_baseline.tuning.native import "
                    "KERNEL as R; E.build(); R.build()")
            old_wall, old_peak = measure(code, env)
            print(f"{args.baseline}'s two kernels, clean build (one compiler at a time): {old_wall:.1f} s, "
                  f"peak memory {old_peak:.2f} GB")
            print(f"  ratio of the wall times: {wall / old_wall:.2f} (at most 0.2 asked)")
    if args.units:
        for name, t, peak, heavy in unit_times():
            print(f"  {name:>16}: {t:5.1f} s, {peak:.2f} GB{'  (heavy: one at a time)' if heavy else ''}")


if __name__ == "__main__":
    main()
