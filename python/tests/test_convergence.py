"""Scenario.converge: the mesh convergence study against the CLI's ``converge --json`` and
against ``Scenario.solve`` on the same meshes, and its bad arguments.

Inputs: scenarios/trunk-small.toml (684 free DOFs; its first refinement 4 392) and a copy with
``[mesh] refine = 1``. Checks: equality with the CLI (same library, same inputs: 1e-12 m), the
level-0 displacement equal to ``solve``'s, the lower bound equal to the change between the
levels, and ValueError for bad inputs.
"""

import json

import numpy as np
import pytest

import softreach
from conftest import TRUNK_SMALL


def test_converge_matches_the_cli_and_solve(trunk, cli, tmp_path):
    study = trunk.converge([[100.0, 0.0, 0.0], [0.0, 30.0, 30.0]], levels=2)
    js = json.loads(
        cli(
            "converge", TRUNK_SMALL, "--levels", "2", "--u", "100,0,0", "--u", "0,30,30",
            "--json", check=False,
        ).stdout
    )
    assert isinstance(study, softreach.Convergence)
    assert study.displacement.shape == (2, 2, 3) and study.u.shape == (2, 3)
    assert [lv["free_dofs"] for lv in study.levels] == [684, 4392]
    assert [lv["free_dofs"] for lv in js["levels"]] == [684, 4392]
    for i in range(2):
        for level in range(2):
            np.testing.assert_allclose(
                study.displacement[level, i],
                js["inputs"][i]["solves"][level]["displacement"],
                atol=1e-12,
            )
    eq = trunk.solve([100.0, 0.0, 0.0])
    np.testing.assert_allclose(study.displacement[0, 0], eq.effector_displacement, atol=1e-12)
    fine = softreach.Scenario.from_toml(
        TRUNK_SMALL.read_text().replace("[mesh]\n", "[mesh]\nrefine = 1\n"),
        base_dir=TRUNK_SMALL.parent,
    )
    np.testing.assert_allclose(
        study.displacement[1, 0], fine.solve([100.0, 0.0, 0.0]).effector_displacement, atol=1e-12
    )
    e = study.estimates[0]
    assert e["kind"] == "lower_bound"
    d0, d1 = study.displacement[:, 0]
    assert e["change"] == pytest.approx(np.linalg.norm(d1 - d0) / np.linalg.norm(d1), rel=1e-12)
    assert study.verdict == js["verdict"] and study.verdict["kind"] == "outside"
    assert not study.converged and not study.interrupted
    assert "2 levels, 2 inputs: outside" in repr(study)


def test_converge_defaults_to_each_actuator_at_its_upper_bound(trunk):
    study = trunk.converge(levels=2)
    np.testing.assert_array_equal(study.u, 100.0 * np.eye(3))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"levels": 1}, "at least 2 levels"),
        ({"levels": 9}, "`[mesh] refine` allows"),
        ({"levels": -1}, "levels must be at least 0"),
        ({"tol": 0.0}, "relative tolerance between 0 and 1"),
        ({"u": [[1.0, 2.0]]}, "input 1 has 2 values but the scenario has 3 actuators"),
        ({"u": [[0.0, 101.0, 0.0]]}, "outside its bounds [0, 100] N"),
    ],
)
def test_converge_rejects_bad_arguments(trunk, kwargs, words):
    with pytest.raises(ValueError) as e:
        trunk.converge(**kwargs)
    assert words in str(e.value)
