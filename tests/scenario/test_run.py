"""scenario/run.py: the methods, the solver drive and the audit of a motion file."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.errors import MotionError, SolverError
from topoik_robot.scenario import (
    audit_motion,
    motion_label,
    parse_scenario,
    resolve_methods,
    run_scenario,
)


def test_methods_come_from_solvers():
    from topoik_robot.scenario import method_names
    from topoik_robot.solver import SOLVERS

    assert method_names() == tuple(SOLVERS) == resolve_methods("all")
    assert resolve_methods("both") == ("topology", "kinematic")
    assert resolve_methods("kinematic,topology,kinematic") == ("kinematic", "topology")
    with pytest.raises(SolverError, match="moon"):
        resolve_methods("topology,moon")


def test_run_scenario_leaves_its_argument_alone(good_toml):
    sc = parse_scenario(good_toml)
    run = run_scenario(sc, ["kinematic"], tolerance=0.02, frames=3)
    assert (run.scenario.tolerance, run.scenario.frames) == (0.02, 3)
    assert (sc.tolerance, sc.frames) == (0.01, 200)


def test_audit_motion_names_its_problems(tmp_path, character, editor_export):
    pose = character.standing_pose()
    bad = np.stack([pose, pose, pose])
    bad[2, 9] = np.nan
    with pytest.raises(MotionError, match=r"nan\.npz.*frame 2"):
        audit_motion(editor_export(tmp_path / "nan.npz", bad))
    np.savez(tmp_path / "noscene.npz", qpos=pose[None])
    with pytest.raises(MotionError, match="--scene"):
        audit_motion(tmp_path / "noscene.npz")
    assert audit_motion(tmp_path / "noscene.npz", "chair").scenario.scene == "chair"
    np.savez(tmp_path / "short.npz", qpos=pose[None, :50])
    with pytest.raises(MotionError, match="50 values"):
        audit_motion(tmp_path / "short.npz", "basic")
    assert motion_label("motion_topology.npz") == "topology"
    assert motion_label("motion_001.npz") == motion_label("walk.npz") == "motion"


def test_bad_solver_settings_are_typed_errors(good_toml):
    from topoik_robot import MotionDatabase, TopoIKError
    from topoik_robot.solver import SOLVERS

    db = MotionDatabase.default("basic")
    for cls in SOLVERS.values():
        for bad in ({"k": 0}, {"latent_dim": 0}, {"iterations": 0}, {"w_t": -1.0}):
            with pytest.raises(SolverError, match=next(iter(bad))):
                cls(db, **bad)
    with pytest.raises(TopoIKError):
        run_scenario(parse_scenario(good_toml.replace("k = 40", "k = 1")), ["topology"], frames=2)
