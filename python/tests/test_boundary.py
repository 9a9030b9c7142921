"""Boundary runs from Python: arrays, summary, surface and files, equal to the CLI's run on
trunk-small; read_boundary, compare, verify and to_csv; bad arguments (issue 14).

Inputs: scenarios/trunk-small.toml with small ray grids (12 x 3, 24 x 4). Checks: shapes and
dtypes; the rows equal the CLI's boundary.csv column for column (same library and settings; the
CSV holds shortest round-trip floats, so the values are compared exactly) except wall times;
the CLI's `compare --json` numbers; error types and messages.
"""

import csv
import json

import numpy as np
import pytest

import softreach
from conftest import TRUNK_SMALL


def read_cli_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_arrays_have_the_documented_shapes(small_boundary):
    b = small_boundary
    m = len(b)
    assert m >= 36 and not b.interrupted
    for name, width in [("points", 3), ("targets", 3), ("tensions", 3)]:
        a = getattr(b, name)
        assert a.shape == (m, width) and a.dtype == np.float64, name
    for name in ("distance", "theta_z", "theta_x", "residual", "wall_seconds"):
        a = getattr(b, name)
        assert a.shape == (m,) and a.dtype == np.float64, name
    for name in ("index", "parent", "iterations"):
        a = getattr(b, name)
        assert a.shape == (m,) and a.dtype == np.int64, name
    for name in ("labels", "status", "kinds", "start"):
        a = getattr(b, name)
        assert a.shape == (m,) and a.dtype.kind == "U", name
    assert set(b.labels) <= {"boundary", "interior", "failed"}
    assert set(b.kinds) <= {"ray", "gap"} and (b.kinds == "ray").sum() == 36
    # The stiff trunk never folds onto itself, and the summary counts the flagged rows.
    assert b.self_contact.shape == (m,) and b.self_contact.dtype == np.bool_
    assert not b.self_contact.any() and b.summary["self_contact"] == 0
    np.testing.assert_array_equal(b.index, np.arange(m))
    np.testing.assert_allclose(
        np.linalg.norm(b.points - b.targets, axis=1), b.distance, rtol=1e-12
    )
    ok = b.labels == "boundary"
    assert ((b.tensions[ok] >= -1e-12) & (b.tensions[ok] <= 100 + 1e-9)).all()
    assert b.n_u == 3 and b.out_dir is None


def test_summary_surface_and_volume(small_boundary):
    b = small_boundary
    s = b.summary
    ops = s["operations"]
    # Solved rays and mirror copies make the sweep; the rows are every solve and copy.
    assert ops["rays"] + ops["ray_copies"] == 36 and ops["ray_copies"] > 0
    assert ops["total"] + ops["ray_copies"] + ops["gap_copies"] == len(b)
    assert s["solver"] == "reduced" and s["threads"] == 2 and s["interrupted"] is False
    assert s["certificate"]["violations"] == 0
    surf = b.surface
    assert surf is not None and surf.stats == s["surface"]
    assert surf.vertices.shape[1] == 3 and surf.vertices.dtype == np.float64
    assert surf.triangles.shape[1] == 3 and surf.triangles.dtype == np.int64
    assert surf.triangles.max() < len(surf.vertices)
    assert surf.folded.shape == (len(surf.triangles),) and surf.folded.dtype == np.bool_
    assert surf.stats["closed"] is True
    np.testing.assert_array_equal(surf.vertices, b.points[surf.rows])
    # The enclosed volume from the triangles (divergence theorem), as the library computes it.
    v = surf.vertices[surf.triangles]
    vol = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0
    assert b.volume == pytest.approx(vol, rel=1e-9) and b.volume > 0


def test_boundary_equals_the_cli_on_trunk_small(trunk, cli, tmp_path):
    cli_dir, py_dir = tmp_path / "cli", tmp_path / "py"
    r = cli("boundary", TRUNK_SMALL, "-o", cli_dir, "--n-z", 24, "--n-x", 4, "--threads", 2)
    assert r.returncode == 0, r.stderr
    b = trunk.boundary(n_z=24, n_x=4, threads=2, out_dir=py_dir, progress=False)
    rows = read_cli_csv(cli_dir / "boundary.csv")
    assert len(rows) == len(b)
    col = lambda k, t=float: np.array([t(x[k]) for x in rows])
    for k, arr in [("px", b.points[:, 0]), ("py", b.points[:, 1]), ("pz", b.points[:, 2]),
                   ("vx", b.targets[:, 0]), ("vz", b.targets[:, 2]),
                   ("u1", b.tensions[:, 0]), ("u3", b.tensions[:, 2]),
                   ("distance", b.distance), ("residual", b.residual)]:
        np.testing.assert_array_equal(col(k), arr, err_msg=k)
    np.testing.assert_array_equal(col("iterations", int), b.iterations)
    assert [x["label"] for x in rows] == list(b.labels)
    assert [x["status"] for x in rows] == list(b.status)
    assert [x["start"] for x in rows] == list(b.start)
    # The same files as the CLI writes.
    for name in ("boundary.csv", "summary.json", "resume.json", "boundary.vtp", "boundary.stl"):
        assert (py_dir / name).exists(), name
    a, c = json.loads((cli_dir / "summary.json").read_text()), b.summary
    assert a["operations"] == c["operations"] and a["counters"]["failed"] == 0
    assert a["surface"]["volume"] == c["surface"]["volume"]
    state = json.loads((py_dir / "resume.json").read_text())
    assert state["complete"] is True and state["rows"] == len(b)
    assert state["fingerprint"] == c["fingerprint"]
    # compare() gives the numbers `softreach compare` prints.
    js = json.loads(cli("compare", cli_dir / "boundary.csv", py_dir / "boundary.csv",
                        "--json").stdout)["comparison"]
    cmp = softreach.compare(cli_dir / "boundary.csv", b, tol=1e-12)
    assert cmp.hausdorff == js["hausdorff"] == 0.0 and cmp.within
    assert cmp.n_a == js["n_a"] and cmp.matched_rows == js["matched_rows"]


def test_to_csv_and_read_boundary_round_trip(small_boundary, tmp_path):
    p = tmp_path / "b.csv"
    small_boundary.to_csv(p)
    back = softreach.read_boundary(p)
    assert len(back) == len(small_boundary) and back.summary is None
    np.testing.assert_array_equal(back.points, small_boundary.points)
    np.testing.assert_array_equal(back.tensions, small_boundary.tensions)
    assert list(back.labels) == list(small_boundary.labels)
    assert back.volume == small_boundary.volume
    assert softreach.compare(back, small_boundary, tol=0.0).within


def test_read_boundary_keeps_the_summary_beside_it(trunk, tmp_path):
    b = trunk.boundary(n_z=8, n_x=2, out_dir=tmp_path, progress=False)
    back = softreach.read_boundary(tmp_path / "boundary.csv")
    assert back.summary["operations"] == b.summary["operations"]


def test_compare_sees_a_moved_point(small_boundary, tmp_path):
    p = tmp_path / "b.csv"
    small_boundary.to_csv(p)
    rows = p.read_text().splitlines()
    hdr = rows[0].split(",")
    f = rows[5].split(",")
    i = hdr.index("px")
    f[i] = repr(float(f[i]) + 0.003)
    rows[5] = ",".join(f)
    p.write_text("\n".join(rows) + "\n")
    c = softreach.compare(small_boundary, p, tol=1e-3)
    assert c.hausdorff == pytest.approx(0.003, rel=1e-3) and not c.within
    assert c.per_row_worst == 4
    assert softreach.compare(small_boundary, p, tol=0.01).within


def test_compare_and_read_boundary_reject_bad_input(tmp_path, small_boundary):
    with pytest.raises(FileNotFoundError):
        softreach.read_boundary(tmp_path / "none.csv")
    (tmp_path / "bad.csv").write_text("index,px,py\n0,1,2\n")
    with pytest.raises(softreach.ScenarioError, match="bad.csv"):
        softreach.read_boundary(tmp_path / "bad.csv")
    with pytest.raises(ValueError, match="tol"):
        softreach.compare(small_boundary, small_boundary, tol=-1.0)
    with pytest.raises(ValueError, match="Boundary objects or paths"):
        softreach._native.compare(small_boundary._native, 3)


@pytest.mark.parametrize(
    "kw, words",
    [
        (dict(solver="fast"), 'unknown ray solver "fast"'),
        (dict(kkt="pardiso"), "pardiso"),
        (dict(threads=0), "threads must be at least 1"),
        (dict(solver="full", threads=2), "not thread-safe"),
        (dict(n_z=1), "n_z must be at least 2"),
        (dict(n_x=0), "n_x at least 1"),
        (dict(resume=True), "resume needs the output folder"),
        (dict(n_z=-3), "n_z must be at least 0, got -3"),
        (dict(n_x=2.5), "n_x must be an integer"),
        (dict(threads=-1), "threads must be at least 0"),
    ],
)
def test_boundary_rejects_bad_arguments(trunk, kw, words):
    with pytest.raises(ValueError) as e:
        trunk.boundary(progress=False, **{"n_z": 8, "n_x": 2, **kw})
    assert words in str(e.value)


def test_full_space_solver_agrees_with_the_cli_and_the_reduced_one(trunk, cli, tmp_path):
    # The extension exports the structured KKT solver's entry point, as the CLI does.
    assert softreach.structured_kkt_active()
    full = trunk.boundary(n_z=8, n_x=2, solver="full", progress=False)
    red = trunk.boundary(n_z=8, n_x=2, solver="reduced", threads=1, progress=False)
    s = full.summary
    assert s["solver"] == "full" and s["threads"] == 1
    assert s["kkt"]["structured"] > 0 and s["kkt"]["structured"] > 10 * s["kkt"]["fallback"]
    assert softreach.compare(full, red, tol=1e-5).within
    r = cli("boundary", TRUNK_SMALL, "-o", tmp_path, "--n-z", 8, "--n-x", 2, "--solver", "full")
    assert r.returncode == 0, r.stderr
    rows = read_cli_csv(tmp_path / "boundary.csv")
    np.testing.assert_array_equal([float(x["px"]) for x in rows], full.points[:, 0])
    np.testing.assert_array_equal([int(x["iterations"]) for x in rows], full.iterations)
    assert json.loads((tmp_path / "summary.json").read_text())["kkt"] == s["kkt"]


def test_mirror_copies_match_a_run_that_solves_every_ray(small_boundary, trunk):
    # trunk-small is its own mirror image about y = 0 (tendons 2 and 3 swapped): rays whose
    # targets mirror earlier ones are copied. Solving every ray must give the same rows.
    b = small_boundary
    copied = b.start == "mirror"
    assert copied.sum() == b.summary["operations"]["ray_copies"] > 0
    assert (b.iterations[copied] == 0).all()
    every = trunk.boundary(n_z=12, n_x=3, threads=2, progress=False, mirror=False)
    assert (every.start != "mirror").all()
    assert every.summary["operations"]["ray_copies"] == 0
    assert len(every) == len(b) and (every.labels == b.labels).all()
    assert np.abs(every.points - b.points).max() < 1e-6


def test_verify_checks_every_row_against_clouds_as_the_cli_does(small_boundary, trunk, cli, tmp_path):
    """softreach.verify against an independent forward cloud (object and file) gives the CLI's
    numbers; a point moved 1 mm towards one row's target beats exactly that row by 1 mm."""
    cloud = trunk.forward(nd=4, threads=2, out_dir=tmp_path / "fw")
    small_boundary.to_csv(tmp_path / "b.csv")
    v = softreach.verify(small_boundary, cloud)
    assert v.passed and v.beaten == 0, v
    assert v.checked == int((small_boundary.labels == "boundary").sum() + (small_boundary.labels == "interior").sum())
    assert v.against == int(cloud.converged.sum())
    assert v.rows.dtype == np.int64 and v.margins.shape == (v.checked,)
    assert v.worst == pytest.approx(v.margins.min(), abs=0.0)
    out = cli("verify", tmp_path / "b.csv", tmp_path / "fw" / "forward.csv", "--json")
    assert out.returncode == 0, out.stderr
    js = json.loads(out.stdout)
    assert js["check"]["worst"] == v.worst and js["check"]["against"] == v.against
    assert js["cloud"] == str(tmp_path / "fw" / "forward.csv")
    # The same numbers from the files, and from the cloud's points as an array.
    from_files = softreach.verify(tmp_path / "b.csv", tmp_path / "fw" / "forward.csv")
    assert from_files.worst == v.worst and (from_files.margins == v.margins).all()
    # One row's point moved 1 mm towards its target, as a second cloud: that row only is beaten.
    row = int(v.rows[7])
    p = small_boundary.points[row]
    t = small_boundary.targets[row]
    closer = p + 1e-3 * (t - p) / np.linalg.norm(t - p)
    w = softreach.verify(small_boundary, cloud, closer[None, :])
    # (Every other row's margin is above -1 mm: its boundary point is reachable, so the moved
    # point is at most 1 mm nearer its target than that point is.)
    assert not w.passed and w.violating_rows[0] == row and w.worst_row == row
    assert w.margins[7] == pytest.approx(-1e-3, rel=1e-9) and w.against == v.against + 1
    two = cli("verify", tmp_path / "b.csv", tmp_path / "fw" / "forward.csv", tmp_path / "b.csv", "--json")
    assert two.returncode == 0, two.stderr
    js = json.loads(two.stdout)
    assert "cloud" not in js and len(js["clouds"]) == 2
    assert js["check"]["against"] == v.against + int((small_boundary.labels == "boundary").sum() + (small_boundary.labels == "interior").sum())


def test_verify_rejects_bad_input(small_boundary, tmp_path):
    with pytest.raises(ValueError, match="at least one cloud"):
        softreach.verify(small_boundary)
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        softreach.verify(small_boundary, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="tol"):
        softreach.verify(small_boundary, np.zeros((1, 3)), tol=-1.0)
    with pytest.raises(ValueError, match="a cloud is"):
        softreach._native.verify(small_boundary._native, [3], 1e-6)
    with pytest.raises(FileNotFoundError):
        softreach.verify(small_boundary, tmp_path / "none.csv")
    (tmp_path / "empty.csv").write_text("px,py,pz\n")
    with pytest.raises(ValueError, match="empty.csv:2: no data rows"):
        softreach.verify(small_boundary, tmp_path / "empty.csv")
    # A cloud without a usable point checks nothing: refused, never passed.
    (tmp_path / "failed.csv").write_text("px,py,pz,converged\nnan,nan,nan,false\n")
    with pytest.raises(ValueError, match="failed.csv: no converged points"):
        softreach.verify(small_boundary, tmp_path / "failed.csv")
    with pytest.raises(ValueError, match="no finite points"):
        softreach.verify(small_boundary, np.full((2, 3), np.nan))
