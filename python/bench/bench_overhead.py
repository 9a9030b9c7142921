"""What calling softreach from Python costs (issue 14's targets), printed as figures:

1. A trunk-small boundary (the scenario's full 72 x 12 sweep, reduced solver, 2 threads, the
   same output folder files) from Python and from the CLI, side by side: each run is a whole
   process (interpreter start, import, scenario, solves, files), A (Python) and B (CLI) in turn,
   the ratio taken pair by pair so that a drifting machine load does not bias it. Target: the
   median ratio <= 1.05.
2. `import softreach` in a fresh interpreter (timed inside it), and a whole
   `python -c "import softreach"` against `python -c pass`. Target: <= 0.2 s.

Usage (after `make python`, from the repository root):

    target/venv/bin/python python/bench/bench_overhead.py [--runs 5] [--threads 2]
        [--scenario scenarios/trunk-small.toml] [--cli target/release/softreach]
"""

import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]

CHILD = """
import sys, softreach
sc = softreach.Scenario.load(sys.argv[1])
b = sc.boundary(threads=int(sys.argv[3]), out_dir=sys.argv[2], progress=False)
print(b.summary["wall_seconds"])
"""


def timed(cmd):
    """Wall time of one whole process (s), its stdout."""
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(map(str, cmd))}")
    return wall, r.stdout


def spread(xs, unit="s", fmt="{:.3f}"):
    f = lambda v: fmt.format(v)
    return f"median {f(statistics.median(xs))} {unit} (min {f(min(xs))}, max {f(max(xs))})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "trunk-small.toml"))
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    ap.add_argument("--cli", default=str(target / "release" / "softreach"))
    ap.add_argument("--import-runs", type=int, default=10)
    a = ap.parse_args()
    py = sys.executable
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="softreach-bench-"))
    try:
        print(f"python {sys.version.split()[0]} ({py}), cli {a.cli}, {os.cpu_count()} cores")
        print(f"load average at start: {os.getloadavg()[0]:.2f}")
        cli_cmd = lambda d: [a.cli, "boundary", a.scenario, "-o", str(d), "--threads",
                             str(a.threads)]
        py_cmd = lambda d: [py, "-c", CHILD, a.scenario, str(d), str(a.threads)]
        # One warm-up each (page cache, first-run effects), not counted.
        timed(cli_cmd(tmp / "w-cli"))
        timed(py_cmd(tmp / "w-py"))
        walls_py, walls_cli, ratios, inner_py, inner_cli = [], [], [], [], []
        for k in range(a.runs):
            wp, out = timed(py_cmd(tmp / f"py{k}"))
            wc, _ = timed(cli_cmd(tmp / f"cli{k}"))
            walls_py.append(wp)
            walls_cli.append(wc)
            ratios.append(wp / wc)
            inner_py.append(float(out.strip()))
            s = json.loads((tmp / f"cli{k}" / "summary.json").read_text())
            inner_cli.append(s["wall_seconds"])
            rows_py = (tmp / f"py{k}" / "boundary.csv").read_text().count("\n")
            rows_cli = (tmp / f"cli{k}" / "boundary.csv").read_text().count("\n")
            if rows_py != rows_cli:
                sys.exit(f"run {k}: {rows_py - 1} rows from Python, {rows_cli - 1} from the CLI")
        rays = s["operations"]
        print(f"boundary  {pathlib.Path(a.scenario).name}, {s['rays']['n_z']} x "
              f"{s['rays']['n_x']} rays + {rays['gap_solves']} gap points, "
              f"{s['solver']} solver, {a.threads} threads, {a.runs} pairs")
        print(f"  python process  {spread(walls_py)}")
        print(f"  cli process     {spread(walls_cli)}")
        print(f"  ratio python/cli per pair  {spread(ratios, unit='', fmt='{:.3f}')}  "
              f"(target <= 1.05)")
        print(f"  run inside the process (summary wall_seconds): python "
              f"{spread(inner_py)}, cli {spread(inner_cli)}")
        print(f"load average at end: {os.getloadavg()[0]:.2f}")

        inner, whole, bare = [], [], []
        probe = "import time; t = time.perf_counter(); import softreach; " \
                "print(time.perf_counter() - t)"
        for _ in range(a.import_runs):
            _, out = timed([py, "-c", probe])
            inner.append(float(out))
            whole.append(timed([py, "-c", "import softreach"])[0])
            bare.append(timed([py, "-c", "pass"])[0])
        print(f"import softreach, inside a fresh interpreter  {spread(inner)}  (target <= 0.2 s)")
        print(f"python -c 'import softreach'  {spread(whole)}; python -c pass  {spread(bare)}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
