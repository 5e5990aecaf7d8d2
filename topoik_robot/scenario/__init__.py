"""Scripted drags from TOML scenario files -> solve -> independent contact audit -> report.

Three parts, data flowing one way:

- :mod:`.spec`: the TOML schema and its validation (:func:`load_scenario` ->
  :class:`Scenario`); every defect is a :class:`~topoik_robot.errors.ScenarioError` naming
  the file, the key and its line. The format: docs/formats.md.
- :mod:`.run`: the solver drive (:func:`run_scenario` -> :class:`ScenarioRun`, every frame
  audited by :class:`~topoik_robot.audit.ContactAudit`), and :func:`audit_motion` for a
  motion file.
- :mod:`.report`: statistics (:func:`build_report`), frames.csv, pictures, tables
  (:func:`summary_table`, :func:`table2`), :func:`write_outputs` and :func:`run_and_write`.

The method names are :data:`topoik_robot.solver.SOLVERS`' (:func:`method_names`), read on
first use, so importing this package does not import the solver.
"""

from __future__ import annotations

from .report import (
    build_report,
    frames_csv,
    key_frames,
    method_summary,
    picture_camera,
    run_and_write,
    summary_table,
    table2,
    write_outputs,
)
from .run import (
    METHOD_GROUPS,
    MethodRun,
    ScenarioRun,
    audit_motion,
    load_database,
    make_solver,
    method_names,
    motion_label,
    resolve_methods,
    run_scenario,
    start_pose,
    start_record,
    target_paths,
)
from .spec import (
    DEFAULT_TOLERANCE,
    Drag,
    Scenario,
    list_scenarios,
    load_scenario,
    parse_scenario,
    resolve_scenario_path,
    scenarios_dir,
)

__all__ = ["DEFAULT_TOLERANCE", "Drag",
           "METHOD_GROUPS", "MethodRun", "Scenario", "ScenarioRun", "audit_motion", "build_report",
           "frames_csv", "key_frames",
           "list_scenarios", "load_database", "load_scenario", "make_solver", "method_names",
           "method_summary", "motion_label", "parse_scenario", "picture_camera",
           "resolve_methods", "resolve_scenario_path", "run_and_write", "run_scenario",
           "scenarios_dir", "start_pose", "start_record", "summary_table", "table2",
           "target_paths", "write_outputs"]

