"""Scenario loading, mesh facts, equilibria, forward clouds and reach, against the CLI's output
for the same inputs, and every kind of bad input (issue 14).

Inputs: scenarios/trunk-small.toml (coarse 3-tendon trunk, 684 free DOFs, quadratic tets) and
one-line edits of it written to a temporary folder. Checks: shapes and dtypes of every array,
equality with the CLI's JSON (same library, same inputs: 1e-12 m), and error types and messages
(the CLI's message, file:line:column: field).
"""

import json
import math
import pathlib

import numpy as np
import pytest

import softreach
from conftest import ROOT, TRUNK_SMALL


def test_load_and_from_toml_build_the_same_model(trunk, tmp_path):
    text = TRUNK_SMALL.read_text()
    other = softreach.Scenario.from_toml(text, base_dir=ROOT / "scenarios")
    assert trunk.path == str(TRUNK_SMALL)
    assert trunk.source == text
    assert trunk.n_tendons == 3 and [t.name for t in trunk.tendons] == ["t1", "t2", "t3"]
    assert trunk.tendons[0] == softreach.Tendon("t1", 0.0, 100.0)
    a, b = trunk.mesh(), other.mesh()
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.tets, b.tets)
    assert other.path == str(ROOT / "scenarios" / "<string>")


def test_from_toml_resolves_mesh_files_against_base_dir():
    text = (ROOT / "scenarios" / "sofa-trunk.toml").read_text()
    sc = softreach.Scenario.from_toml(text, base_dir=ROOT / "scenarios")
    assert sc.mesh().n_nodes > 0
    with pytest.raises(softreach.ScenarioError) as e:
        softreach.Scenario.from_toml(text, base_dir=ROOT)
    assert f"mesh file {ROOT}/meshes/trunk.vtk does not exist" in str(e.value)
    assert str(e.value).startswith(f"{ROOT}/<string>:")


def test_mesh_arrays_match_the_cli(trunk, cli):
    m = trunk.mesh()
    js = json.loads(cli("mesh", TRUNK_SMALL, "--json").stdout)
    assert m.nodes.shape == (js["nodes"], 3) and m.nodes.dtype == np.float64
    assert m.tets.shape == (js["tets"], 10) and m.tets.dtype == np.int64
    assert m.order == js["order"] == 2
    assert m.free_dofs == js["free_dofs"] == 684
    assert m.fixed.dtype == np.bool_ and m.fixed.shape == (js["nodes"],)
    assert 3 * int((~m.fixed).sum()) == m.free_dofs
    assert m.radius_ratio.shape == (js["tets"],) and m.radius_ratio.dtype == np.float64
    assert m.quality["min"] == pytest.approx(js["quality"]["min"], abs=1e-15)
    assert m.quality["min"] == pytest.approx(m.radius_ratio.min(), abs=1e-15)
    assert m.volume == pytest.approx(js["volume"], rel=1e-14)
    np.testing.assert_allclose(m.bounding_box, js["bounding_box"], atol=1e-15)
    np.testing.assert_allclose(m.effector, js["effector"], atol=1e-15)
    assert m.stiffness_nnz == js["stiffness_nnz"]
    assert m.tets.min() == 0 and m.tets.max() == m.n_nodes - 1
    assert "684 free DOFs" in repr(m)


def test_solve_matches_the_cli(trunk, cli):
    eq = trunk.solve([60.0, 20.0, 0.0])
    js = json.loads(cli("solve", TRUNK_SMALL, "--u", "60,20,0", "--json").stdout)
    assert eq.converged and js["converged"]
    assert eq.iterations == js["iterations"]
    np.testing.assert_allclose(eq.effector, js["effector"], atol=1e-12)
    np.testing.assert_allclose(eq.effector_displacement, js["displacement"], atol=1e-12)
    np.testing.assert_allclose(eq.tendon_lengths, js["tendon_lengths"], atol=1e-12)
    assert eq.residual == pytest.approx(js["residual"], rel=1e-6, abs=1e-15)
    n = trunk.mesh().n_nodes
    for a in (eq.displacement, eq.positions):
        assert a.shape == (n, 3) and a.dtype == np.float64
    assert eq.q.shape == (684,) and eq.effector.shape == (3,)
    # The displacement field is the deformed minus the rest positions, zero on the support.
    m = trunk.mesh()
    np.testing.assert_allclose(eq.positions - m.nodes, eq.displacement, atol=1e-15)
    assert np.abs(eq.displacement[m.fixed]).max() == 0.0
    assert np.abs(eq.displacement).max() > 1e-3


def test_solve_defaults_to_zero_tension(trunk):
    eq = trunk.solve()
    assert list(eq.u) == [0.0, 0.0, 0.0] and eq.converged


@pytest.mark.parametrize(
    "u, words",
    [
        ([1.0, 2.0], "u has 2 values but the scenario has 3 tendons (t1, t2, t3)"),
        ([0.0, 101.0, 0.0], "u[1]: tendon t2 is 101 N, outside its bounds [0, 100] N"),
        ([-1.0, 0.0, 0.0], "outside its bounds"),
        ([math.nan, 0.0, 0.0], "outside its bounds"),
    ],
)
def test_solve_rejects_bad_tensions(trunk, u, words):
    with pytest.raises(ValueError) as e:
        trunk.solve(u)
    assert words in str(e.value)
    assert not isinstance(e.value, softreach.ScenarioError)


def bad_scenario(tmp_path, old, new):
    text = TRUNK_SMALL.read_text()
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("poisson = 0.45", "poisson = 0.5", "material.poisson"),
        ("young = 1.8e7", "young = -1.0", "material.young"),
        ("layers = 6", "layers = 6\nlayer = 3", "mesh"),
        ("max_tension = 100.0", 'max_tension = "a lot"', "tendon"),
        ("rings = 1", "rings = [1", ""),
    ],
)
def test_scenario_errors_carry_the_cli_message(tmp_path, cli, old, new, field):
    p = bad_scenario(tmp_path, old, new)
    with pytest.raises(softreach.ScenarioError) as e:
        softreach.Scenario.load(p)
    assert isinstance(e.value, ValueError)
    msg = str(e.value)
    r = cli("mesh", p)
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {msg}"
    assert msg.startswith(f"{p}:")
    line = int(msg.split(":")[1])
    assert 1 <= line <= len(p.read_text().splitlines())
    assert field in msg
    # The same text parsed from a string names <string> at the same line and column.
    with pytest.raises(softreach.ScenarioError) as e2:
        softreach.Scenario.from_toml(p.read_text())
    assert str(e2.value).replace("<string>", str(p), 1) == msg


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        softreach.Scenario.load(tmp_path / "nope.toml")
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00mesh")
    with pytest.raises(softreach.ScenarioError, match="not UTF-8"):
        softreach.Scenario.load(tmp_path / "binary.toml")


def test_forward_grid_and_samples(trunk):
    f = trunk.forward(nd=3, threads=2)
    assert len(f) == 27
    assert f.points.shape == (27, 3) and f.points.dtype == np.float64
    assert f.tensions.shape == (27, 3) and f.converged.dtype == np.bool_
    assert f.index.dtype == np.int64 and sorted(f.index) == list(range(27))
    assert set(np.unique(f.tensions)) == {0.0, 50.0, 100.0}
    assert f.converged.all() and f.summary["points"] == 27
    # The grid's zero-tension point is the rest equilibrium that solve() finds.
    rest = f.points[np.all(f.tensions == 0.0, axis=1)][0]
    np.testing.assert_allclose(rest, trunk.solve().effector, atol=1e-9)
    s1 = trunk.forward(samples=7, seed=3, threads=1)
    s2 = trunk.forward(samples=7, seed=3, threads=2)
    s3 = trunk.forward(samples=7, seed=4)
    np.testing.assert_array_equal(s1.tensions, s2.tensions)
    np.testing.assert_allclose(s1.points, s2.points, atol=1e-12)
    assert not np.array_equal(s1.tensions, s3.tensions)
    assert ((s1.tensions >= 0) & (s1.tensions <= 100)).all()


def test_forward_with_a_folder_writes_the_cli_files_and_refuses_a_second_resume(trunk, tmp_path):
    f = trunk.forward(nd=3, threads=2, out_dir=tmp_path)
    assert len(f) == 27 and not f.interrupted
    for name in ["forward.csv", "forward.vtp", "summary.json", "resume.json"]:
        assert (tmp_path / name).is_file(), name
    assert len((tmp_path / "forward.csv").read_text().splitlines()) == 1 + 27
    state = json.loads((tmp_path / "resume.json").read_text())
    assert state["complete"] is True and state["rows"] == 27
    assert state["resume"] == f"scenario.forward(nd=3, out_dir={str(tmp_path)!r}, resume=True)"
    assert f.summary["mesh"]["model"] == json.loads(
        (tmp_path / "summary.json").read_text())["mesh"]["model"]
    with pytest.raises(ValueError, match="nothing to resume"):
        trunk.forward(nd=3, out_dir=tmp_path, resume=True)
    with pytest.raises(ValueError, match="is missing"):
        trunk.forward(nd=3, out_dir=tmp_path / "never-run", resume=True)
    with pytest.raises(ValueError, match="output folder"):
        trunk.forward(nd=3, resume=True)


def test_forward_quasi_random_sequences(trunk):
    a = trunk.forward(samples=16, sequence="sobol", seed=5, threads=2)
    b = trunk.forward(samples=16, sequence="sobol", seed=5, threads=1)
    c = trunk.forward(samples=16, sequence="sobol", seed=6)
    assert len(a) == 16 and a.converged.all()
    np.testing.assert_array_equal(a.tensions, b.tensions)
    assert not np.array_equal(a.tensions, c.tensions)
    assert a.summary["sampling"]["kind"] == "sobol" and a.summary["sampling"]["seed"] == 5
    # Owen-scrambled Sobol points are stratified: each of the 16 intervals of width 1/16 of
    # one tension's range holds exactly one of the first 16 points.
    for k in range(3):
        cells = np.floor(a.tensions[:, k] / 100.0 * 16).astype(int)
        assert sorted(cells) == list(range(16)), cells
    h = trunk.forward(samples=8, sequence="halton")
    assert h.summary["sampling"]["kind"] == "halton"


def test_forward_resume_call_names_every_argument_that_decides_the_points(trunk, tmp_path):
    """The call stored in resume.json, run afresh (resume=False) in another folder, gives the
    same inputs as the run it was stored by, for a folder whose name needs quoting."""
    out = tmp_path / "run 'one'"
    a = trunk.forward(samples=9, sequence="halton", seed=4, far_step=0.0, threads=2,
                      out_dir=out)
    call = json.loads((out / "resume.json").read_text())["resume"]
    assert call.startswith("scenario.forward(samples=9, sequence='halton', seed=4, far_step=0.0,")
    again = eval(call.replace("resume=True", "resume=False").replace(
        repr(str(out)), repr(str(tmp_path / "again"))), {"scenario": trunk})
    np.testing.assert_array_equal(a.tensions, again.tensions)
    assert a.summary["settings"] == again.summary["settings"]


def test_forward_far_step_is_recorded_and_changes_no_point_without_a_coarse_level(trunk):
    """trunk-small is too small for a coarse level, so every point continues as before; the
    summary records the setting (left out at its default)."""
    a = trunk.forward(nd=3)
    b = trunk.forward(nd=3, far_step=0.0)
    assert (a.points == b.points).all()
    assert "far_step" not in a.summary["settings"]["chord"]
    assert b.summary["settings"]["chord"]["far_step"] == 0.0


@pytest.mark.parametrize(
    "kw, words",
    [
        (dict(), "give nd"),
        (dict(nd=3, samples=4), "not both"),
        (dict(nd=1), "nd must be at least 2"),
        (dict(samples=0), "samples"),
        (dict(nd=3, threads=0), "threads must be at least 1"),
        (dict(nd=-2), "nd must be at least 0"),
        (dict(samples=4, seed=-1), "seed must be at least 0"),
        (dict(nd="3"), "nd must be an integer"),
        (dict(samples=4, sequence="lattice"), "sequence must be random, sobol or halton"),
        (dict(nd=3, sequence="sobol"), "sequence applies to samples"),
        (dict(nd=3, far_step=-1.0), "far step \\(far_step\\) must be a fraction >= 0"),
    ],
)
def test_forward_rejects_bad_arguments(trunk, kw, words):
    with pytest.raises(ValueError, match=words):
        trunk.forward(**kw)


def test_reach_matches_the_cli(trunk, cli):
    target = [0.02, 0.01, 0.18]
    r = trunk.reach(target)
    js = json.loads(cli("reach", TRUNK_SMALL, "--target", "0.02,0.01,0.18", "--json").stdout)
    assert r.reachable == js["reachable"]
    assert r.distance == pytest.approx(js["distance"], abs=1e-12)
    np.testing.assert_allclose(r.closest, js["closest"], atol=1e-12)
    np.testing.assert_allclose(r.u, js["u"], atol=1e-9)
    assert r.closest.shape == (3,) and r.u.shape == (3,)
    # The tensions it reports do reach the closest point.
    np.testing.assert_allclose(trunk.solve(r.u).effector, r.closest, atol=1e-7)
    # A point the tip reaches at rest is reachable.
    assert trunk.reach(list(trunk.solve().effector)).reachable


@pytest.mark.parametrize(
    "target, tol, words",
    [
        ([0.0, 0.0], 1e-4, "three finite numbers"),
        ([0.0, math.inf, 0.0], 1e-4, "three finite numbers"),
        ([0.0, 0.0, 0.1], 0.0, "tol must be a positive length"),
    ],
)
def test_reach_rejects_bad_targets(trunk, target, tol, words):
    with pytest.raises(ValueError, match=words):
        trunk.reach(target, tol=tol)


def test_no_equilibrium_raises_equilibrium_error_with_the_cli_message(tmp_path, cli):
    p = bad_scenario(tmp_path, "[loads]", "[solver]\nmax_iterations = 1\n\n[loads]")
    sc = softreach.Scenario.load(p)
    with pytest.raises(softreach.EquilibriumError) as e:
        sc.solve([100.0, 0.0, 0.0])
    assert isinstance(e.value, softreach.SolverError) and isinstance(e.value, RuntimeError)
    r = cli("solve", p, "--u", "100,0,0")
    assert r.returncode == 3
    assert r.stderr.strip() == f"error: {e.value}"
    assert "equilibrium not found" in str(e.value)


def test_forward_marks_excluded_self_contact_points(cli, tmp_path):
    # The curled beam: at its upper bound the tip lies inside the body.
    text = (ROOT / "scenarios" / "beam-curl.toml").read_text()
    exclude = text.replace('self_contact = "flag"', 'self_contact = "exclude"')
    f = softreach.Scenario.from_toml(exclude, base_dir=ROOT / "scenarios").forward(nd=9)
    assert f.excluded.dtype == np.bool_ and f.excluded.shape == (9,)
    assert f.converged.all() and 0 < f.excluded.sum() < 9
    assert f.excluded[np.argmax(f.tensions[:, 0])], "the 8 N point is inside the body"
    assert f.summary["excluded"] == int(f.excluded.sum())
    # The CLI writes the same marks into forward.csv.
    path = tmp_path / "curl.toml"
    path.write_text(exclude)
    r = cli("forward", str(path), "-o", str(tmp_path / "fwd"), "--nd", "9")
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "fwd" / "forward.csv").read_text().splitlines()
    assert rows[0].endswith(",excluded")
    marks = [row.split(",")[-1] == "1" for row in rows[1:]]
    assert marks == list(f.excluded)
    # Flagging only: nothing is checked, so nothing is marked.
    plain = softreach.Scenario.from_toml(text, base_dir=ROOT / "scenarios").forward(nd=9)
    assert not plain.excluded.any()


def test_actuators_list_tendons_then_cavities(trunk, tmp_path):
    assert trunk.n_actuators == 3
    assert trunk.actuators[0] == softreach.Actuator("tendon", "t1", 0.0, 100.0, "N")
    # A hollow cube: 3 x 3 x 3 cells of 6 tetrahedra, the middle cell removed.
    n, h = 3, 0.01
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k
    pts = [(i * h, j * h, k * h) for i in range(n + 1) for j in range(n + 1) for k in range(n + 1)]
    tets = []
    for i in range(n):
        for j in range(n):
            for k in range(n):
                if (i, j, k) == (1, 1, 1):
                    continue
                c = lambda a, b, d: idx(i + a, j + b, k + d)
                ring = [c(1, 0, 0), c(1, 1, 0), c(0, 1, 0), c(0, 1, 1), c(0, 0, 1), c(1, 0, 1)]
                for s in range(6):
                    tets.append((c(0, 0, 0), ring[s], ring[(s + 1) % 6], c(1, 1, 1)))
    lines = ["# vtk DataFile Version 2.0", "hollow", "ASCII", "DATASET UNSTRUCTURED_GRID",
             f"POINTS {len(pts)} double"]
    lines += [f"{x} {y} {z}" for x, y, z in pts]
    lines += [f"CELLS {len(tets)} {5 * len(tets)}"] + ["4 %d %d %d %d" % t for t in tets]
    lines += [f"CELL_TYPES {len(tets)}"] + ["10"] * len(tets)
    (tmp_path / "hollow.vtk").write_text("\n".join(lines) + "\n")
    toml = """
[mesh]
file = "hollow.vtk"
order = 2
[material]
model = "neo-hookean"
young = 1e5
poisson = 0.3
density = 0
[fixed]
box = [[-1e-6, -1, -1], [1e-6, 1, 1]]
[effector]
point = [0.025, 0.015, 0.015]
[[cavity]]
name = "chamber"
inside = [0.015, 0.015, 0.015]
max_pressure = 1e4
"""
    sc = softreach.Scenario.from_toml(toml, base_dir=tmp_path)
    assert sc.n_tendons == 0 and sc.n_actuators == 1
    assert sc.actuators == [softreach.Actuator("cavity", "chamber", 0.0, 1e4, "Pa")]
    rest, inflated = sc.solve(), sc.solve([5e3])
    assert inflated.effector[0] > rest.effector[0]
    with pytest.raises(ValueError, match="cavity chamber"):
        sc.solve([2e4])
