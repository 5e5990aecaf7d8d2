"""Full contact audits of the four paper experiments (section 7, Table 2, Figs. 6-8).

Runs every packaged scenario (sim/scenarios/*.toml) at its full length with the four
methods (topology and CH05, with and without contacts) and writes
benchmarks/results/audits.json and benchmarks/results/audits.md (the paper's Table 2 plus
penetration columns). Usage:

    MUJOCO_GL=egl python benchmarks/bench_audits.py [--out DIR] [--frames N] [--pictures]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from topoik_robot._atomic import atomic_write_text
from topoik_robot.scenario import (
    list_scenarios,
    run_and_write,
    summary_table,
    table2,
)

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    ap.add_argument("--frames", type=int, default=None, help="override frames (default: file)")
    ap.add_argument("--pictures", action="store_true",
                    help="also write per-scenario folders with plots and key frames")
    args = ap.parse_args(argv)
    reports, errors = [], {}
    t0 = time.perf_counter()
    for path in list_scenarios():
        print(f"== {path.stem}", flush=True)
        try:
            rep = run_and_write(path, args.out / path.stem if args.pictures else None,
                                frames=args.frames, pictures=args.pictures)
        except Exception as exc:
            errors[path.stem] = f"{type(exc).__name__}: {exc}"
            traceback.print_exc()
            continue
        reports.append(rep)
        print(summary_table(rep), flush=True)
    elapsed = time.perf_counter() - t0
    meta = {"python": sys.version.split()[0], "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "elapsed_s": elapsed}
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "audits.json",
                      json.dumps({"meta": meta, "scenarios": reports, "errors": errors},
                                 indent=2) + "\n")
    md = ["# Contact audits (paper section 7)", "",
          "Full scenario runs (`benchmarks/bench_audits.py`). Times: median ms per frame; "
          "penetration: frames with self/object penetration deeper than the tolerance (1 cm), "
          "max depth in mm; drag err: median distance of the dragged joint to its target, mm.",
          "", table2(reports, markdown=True), ""]
    if errors:
        md += ["Failed scenarios:", ""] + [f"- {k}: {v}" for k, v in errors.items()] + [""]
    md += [f"{elapsed:.0f} s on {meta['processor']} ({meta['cpus']} CPUs), Python {meta['python']}.", ""]
    atomic_write_text(args.out / "audits.md", "\n".join(md))
    print(table2(reports))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
