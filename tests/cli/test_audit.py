"""``topoik audit``: short end-to-end audits of the shipped scenarios, and a missing scenario."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from topoik_robot.cli import build_parser, main
from topoik_robot.errors import ScenarioError, UsageError
from topoik_robot.scenario import list_scenarios
from topoik_robot.solver import SOLVERS


@pytest.mark.parametrize("name", ["basic", "ladder", "chair_setup1", "chair_setup2"])
def test_short_audit_end_to_end(name, tmp_path, capsys):
    path = [p for p in list_scenarios() if p.stem == name][0]
    out = tmp_path / name
    assert main(["audit", str(path), "--out", str(out), "--frames", "120", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    report = json.loads((out / "report.json").read_text())
    assert printed["methods"].keys() == report["methods"].keys() == set(SOLVERS)
    assert report["frames"] == 120 and report["db_size"] > 0
    for m in SOLVERS:
        s = report["methods"][m]
        for key in ("frames", "penetrating_frames", "max_depth", "mean_depth", "worst_pairs",
                    "dragged_error_median", "dragged_error_p90", "frame_time_median_ms",
                    "frame_time_p90_ms", "db_size", "floor_frames"):
            assert key in s, key
        assert s["frames"] == 120
        motion = np.load(out / f"motion_{m}.npz", allow_pickle=False)
        assert motion["qpos"].shape == (120, 57) and float(motion["fps"]) > 0
        assert np.all(np.isfinite(motion["qpos"]))
    rows = list(csv.DictReader((out / "frames.csv").open()))
    assert len(rows) == 120 * len(SOLVERS) and {r["method"] for r in rows} == set(SOLVERS)
    assert (out / "penetration.png").stat().st_size > 1000
    assert list((out / "frames").glob("frame_*.png"))
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temp files
    # Acceptance, on any machine and at any frame count: with contact constraints neither
    # method penetrates deeper than 1 cm, and the dragged joint follows its target.
    for m in ("topology", "kinematic"):
        s = report["methods"][m]
        assert s["penetrating_frames"] == 0, (m, s["worst_pairs"])
        assert s["dragged_error_median"] <= 0.01
    PAPER_CH05[name] = report["methods"]["kinematic-paper"]["penetrating_frames"]


#: Penetrating frames of CH05 as published, per scenario (filled by the audits above).
PAPER_CH05: dict[str, int] = {}


def test_ch05_as_published_penetrates_in_the_showcases():
    """The scenarios are the paper's showcases: without contact constraints, CH05 passes a
    limb through the body in some of them (how many frames depends on the machine)."""
    if len(PAPER_CH05) < 4:
        pytest.skip("runs after the four end-to-end audits")
    assert sum(PAPER_CH05.values()) > 0, PAPER_CH05


def test_rejects_missing_scenario(tmp_path):
    # the command's own function, so that the error's type is checked, not only the exit code
    args = build_parser().parse_args(["audit"])
    with pytest.raises(UsageError):
        args.func(args)
    args = build_parser().parse_args(["audit", str(tmp_path / "none.toml")])
    with pytest.raises(ScenarioError):
        args.func(args)
