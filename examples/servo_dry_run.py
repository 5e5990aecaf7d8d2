"""A servo dry run: play a packaged scenario on the emulated OP3 bus and export the ticks.

    python examples/servo_dry_run.py [--out ticks.csv]

The same as ``topoik servo play basic --port mock --export ticks.csv --yes``: the basic
scenario is synthesized (contact-safe), retargeted to the OP3's 20 servos, moved out of
the robot's own self-contact, checked pose by pose (limits, speed, self-penetration) and
streamed through the real dynamixel-sdk to the emulated bus (16 ms USB latency, as an
FTDI adapter has by default). Every cycle's goal ticks land in a CSV, one column a joint.
"""

import argparse
import csv
import sys
from pathlib import Path

from topoik_robot.cli import main as topoik


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("ticks.csv"))
    args = ap.parse_args()
    code = topoik(["servo", "play", "basic", "--port", "mock", "--export", str(args.out),
                   "--yes"])
    if code != 0:
        return code
    with args.out.open() as f:
        rows = list(csv.DictReader(f))
    joints = [c for c in rows[0] if c not in ("time_s", "cycle", "t")]
    print(f"{len(rows)} cycles exported to {args.out}, {len(joints)} servo columns "
          f"({', '.join(joints[:4])}, ...)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
