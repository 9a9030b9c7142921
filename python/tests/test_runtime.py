"""What a Python user expects of long calls (issue 14): the GIL is released during solves,
Ctrl-C raises KeyboardInterrupt with the finished rows kept and resumable, progress shows on a
terminal and nowhere else; and the stubs and docstrings cover the API.

Inputs: scenarios/trunk-small.toml. The interruption runs in a child Python process that
sends itself SIGINT one second into a 144 x 18 sweep in one thread (4.0 s of work on the
2-core machine, measured by the CLI; a 48 x 6 sweep took 1.0 s there, too close to the signal);
the resumed run is compared with an uninterrupted one (the continued chains start from
rebuilt states, so values agree to the solvers' tolerance: 1e-6 m).
"""

import ast
import inspect
import json
import os
import pathlib
import pty
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import softreach
from conftest import TRUNK_SMALL

CHILD = r"""
import json, os, signal, sys, threading
import softreach
# Python installs its KeyboardInterrupt handler only when SIGINT is not ignored at start-up
# (a background job of a non-interactive shell starts with it ignored): install it here.
signal.signal(signal.SIGINT, signal.default_int_handler)
sc = softreach.Scenario.load(sys.argv[1])
threading.Timer(float(sys.argv[3]), lambda: os.kill(os.getpid(), signal.SIGINT)).start()
try:
    b = sc.boundary(n_z=144, n_x=18, threads=1, out_dir=sys.argv[2], progress=False)
    print(json.dumps({"finished": len(b)}))
except KeyboardInterrupt as e:
    p = e.partial
    print(json.dumps({"interrupted": len(p), "flag": p.interrupted,
                      "summary": p.summary["interrupted"], "out_dir": p.out_dir}))
"""


def test_ctrl_c_keeps_the_finished_rows_and_resume_completes(trunk, tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-c", CHILD, str(TRUNK_SMALL), str(out), "1.0"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert "interrupted" in res, f"the run finished before the signal: {res}"
    assert res["flag"] is True and res["summary"] is True and res["out_dir"] == str(out)
    kept = res["interrupted"]
    assert kept > 0
    state = json.loads((out / "resume.json").read_text())
    assert state["complete"] is False and state["rows"] == kept
    # The stored call is the run's own: evaluated with the scenario it continues the run.
    assert state["resume"] == (
        f"scenario.boundary(n_z=144, n_x=18, out_dir={str(out)!r}, resume=True)")
    assert len((out / "boundary.csv").read_text().splitlines()) == 1 + kept
    # Other settings are refused; the same ones continue the run.
    with pytest.raises(ValueError, match="its settings changed"):
        trunk.boundary(n_z=40, n_x=6, threads=1, out_dir=out, resume=True, progress=False)
    resumed = eval(state["resume"], {"scenario": trunk})
    assert not resumed.interrupted and resumed.summary["resumed_rows"] == kept
    assert json.loads((out / "resume.json").read_text())["complete"] is True
    whole = trunk.boundary(n_z=144, n_x=18, threads=2, progress=False)
    assert kept < len(whole)
    assert len(resumed) == len(whole)
    np.testing.assert_array_equal(resumed.labels, whole.labels)
    np.testing.assert_allclose(resumed.points, whole.points, atol=1e-6)
    with pytest.raises(ValueError, match="nothing to resume"):
        trunk.boundary(n_z=144, n_x=18, out_dir=out, resume=True, progress=False)


def test_ctrl_c_during_a_solve_in_memory_raises_keyboard_interrupt():
    code = CHILD.replace("out_dir=sys.argv[2], ", "")
    r = subprocess.run(
        [sys.executable, "-c", code, str(TRUNK_SMALL), "-", "0.8"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert "interrupted" in res, f"the run finished before the signal: {res}"
    assert res["interrupted"] > 0 and res["out_dir"] is None


def test_the_gil_is_released_during_a_boundary_run(trunk):
    ticks = 0
    done = threading.Event()

    def count():
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.perf_counter()
    try:
        trunk.boundary(n_z=96, n_x=12, threads=1, progress=False)
    finally:
        done.set()
        t.join()
    wall = time.perf_counter() - t0
    # With the GIL held the counter could not run at all during the sweep (2.4 s on the 2-core
    # machine by the CLI; a 24 x 4 sweep had become too short, 0.48 s);
    # released, it ticks about once per millisecond (at least 50 per second on a busy machine).
    assert wall > 0.5
    assert ticks > 50 * wall, (ticks, wall)


def test_a_progress_callable_sees_the_run_and_can_stop_it(trunk):
    calls = []
    b = trunk.boundary(n_z=12, n_x=3, threads=2, progress=lambda *a: calls.append(a))
    assert calls and calls[-1] == (len(b), len(b), 0)
    done = [c[0] for c in calls]
    assert done == sorted(done) and all(p >= 36 for _, p, _ in calls)

    class Enough(Exception):
        pass

    def stop(done, planned, failed):
        if done >= 5:
            raise Enough(done)

    with pytest.raises(Enough):
        trunk.boundary(n_z=48, n_x=6, threads=1, progress=stop)


PROGRESS = r"""
import sys, softreach
sc = softreach.Scenario.load(sys.argv[1])
sc.boundary(n_z=12, n_x=3, threads=1, progress=sys.argv[2] == "on")
sc.forward(nd=3, threads=1, progress=sys.argv[2] == "on")
print("done")
"""


def run_on_terminal(args):
    """Run a child with stderr on a pseudo-terminal; return (stdout, terminal text)."""
    master, slave = pty.openpty()
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    out = p.stdout.read()
    p.wait(timeout=120)
    os.close(master)
    return out, b"".join(chunks).decode(errors="replace")


def test_progress_shows_on_a_terminal_only():
    args = [sys.executable, "-c", PROGRESS, str(TRUNK_SMALL)]
    out, tty = run_on_terminal(args + ["on"])
    assert "done" in out
    assert "boundary: " in tty and "forward: " in tty and "ETA" in tty
    out, tty = run_on_terminal(args + ["off"])
    assert "done" in out and tty == ""
    piped = subprocess.run(args + ["on"], capture_output=True, text=True, timeout=120)
    assert piped.stdout.strip() == "done" and piped.stderr == ""


def test_stubs_match_the_extension():
    import softreach._native as native

    stub = pathlib.Path(softreach.__file__).with_name("_native.pyi")
    tree = ast.parse(stub.read_text())
    declared = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    public = {n for n in dir(native) if not n.startswith("_")}
    assert declared == public
    for cls in tree.body:
        if isinstance(cls, ast.ClassDef) and cls.name.startswith("Native"):
            methods = {f.name for f in cls.body if isinstance(f, ast.FunctionDef)}
            actual = {m for m in dir(getattr(native, cls.name)) if not m.startswith("_")}
            actual |= {"__len__"} if hasattr(getattr(native, cls.name), "__len__") else set()
            assert methods == actual, cls.name
    assert (stub.parent / "py.typed").exists()


def test_every_public_item_is_documented_and_typed():
    for name in softreach.__all__:
        obj = getattr(softreach, name)
        assert inspect.getdoc(obj), name
        if inspect.isclass(obj) and obj.__module__ == "softreach":
            for attr, member in vars(obj).items():
                if attr.startswith("_") or not callable(getattr(member, "__func__", member)):
                    continue
                assert inspect.getdoc(member), f"{name}.{attr}"
                sig = inspect.signature(getattr(obj, attr))
                assert sig.return_annotation is not inspect.Signature.empty, f"{name}.{attr}"
    for fn in (softreach.compare, softreach.read_boundary):
        assert inspect.signature(fn).return_annotation is not inspect.Signature.empty


def test_the_example_plots_a_boundary_over_a_cloud(tmp_path):
    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "plot_trunk.py"
    out = tmp_path / "fig.png"
    r = subprocess.run(
        [sys.executable, str(example), "--scenario", str(TRUNK_SMALL), "--n-z", "12",
         "--n-x", "3", "--nd", "3", "--threads", "2", "-o", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert f"wrote {out}" in r.stdout and "27 cloud points" in r.stdout
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000



FORWARD_CHILD = r"""
import json, os, signal, sys, threading, time
import softreach
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in CHILD
# Python installs its KeyboardInterrupt handler only when SIGINT is not ignored at start-up
# (a background job of a non-interactive shell starts with it ignored): install it here.
signal.signal(signal.SIGINT, signal.default_int_handler)
sc = softreach.Scenario.load(sys.argv[1])
# Time 8^3 = 512 points here, in this process and under its load, and signal the 16^3 = 4096
# points' walk after that long: its points are cheaper (closer neighbours), but not 8 times.
t0 = time.perf_counter()
sc.forward(nd=8, threads=1)
block = time.perf_counter() - t0
threading.Timer(float(sys.argv[2]) * block, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
try:
    c = sc.forward(nd=16, threads=1)
    print(json.dumps({"finished": len(c)}))
except KeyboardInterrupt as e:
    p = e.partial
    print(json.dumps({"interrupted": len(p), "flag": p.interrupted,
                      "converged": int(p.converged.sum()), "rows": p.tensions.shape[0],
                      "index": [int(i) for i in p.index], "points": p.points.tolist()}))
"""


def test_ctrl_c_during_forward_keeps_every_finished_point(trunk):
    # A walk of 16^3 = 4096 points (one thread), signalled after the time the child took for
    # 512 points (nd = 8), so some points are done and most are not whatever the machine's
    # load. (Timed here, in the parent, and signalled after three times that, the walk once
    # finished first: the finer grid's points are cheaper, and the load changed between the
    # two processes.)
    r = subprocess.run(
        [sys.executable, "-c", FORWARD_CHILD, str(TRUNK_SMALL), "1.0"],
        capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert "interrupted" in res, f"the run finished before the signal: {res}"
    kept = res["interrupted"]
    # Every point finished before the signal, not whole blocks only.
    assert 0 < kept < 16 ** 3, kept
    assert res["flag"] is True and res["rows"] == kept and res["converged"] == kept
    # The kept rows are the grid's own: each block starts from rest and the stop only cuts
    # it short, so they equal an uninterrupted run's rows at the same indices.
    whole = trunk.forward(nd=16, threads=1)
    assert not whole.interrupted and len(whole) == 16 ** 3
    at = {int(i): k for k, i in enumerate(whole.index)}
    rows = [at[i] for i in res["index"]]
    np.testing.assert_allclose(np.array(res["points"]), whole.points[rows], atol=1e-12)


def test_the_versions_match_the_cli(cli):
    """The extension and the CLI built from one checkout report one version, one Ipopt and one
    model revision (a stale extension beside a rebuilt CLI fails here)."""
    out = cli("--version")
    assert out.returncode == 0, out.stderr
    expected = (
        f"softreach {softreach.__version__}, model revision {softreach.model_revision} "
        f"(Ipopt {softreach.ipopt_version})"
    )
    assert out.stdout.strip() == expected
    assert isinstance(softreach.model_revision, int) and softreach.model_revision >= 2
