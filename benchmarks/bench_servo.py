"""Servo path cost: retargeting per frame, and one control cycle through the SDK into the emulator.

Run: ``python benchmarks/bench_servo.py``. A 50 Hz stream leaves 20 ms per cycle; the
host-side cost of a cycle (sync write + sync read, SDK packet building and parsing) is what
this measures, with the bus emulator standing in for the wire.
"""

from __future__ import annotations

import time

import numpy as np

from topoik_robot.character import Character
from topoik_robot.servo import DynamixelDriver, MockBus, Retargeter, ServoHumanoid, ServoMap


def main() -> None:
    ch = Character()
    rt = Retargeter(ch)
    smap = ServoMap.load()
    robot = ServoHumanoid()
    rng = np.random.default_rng(0)
    poses = np.repeat(ch.standing_pose()[None], 500, axis=0)
    poses[:, ch.hinge_qpos] += rng.normal(scale=0.2, size=(500, len(ch.hinge_qpos)))

    t = time.perf_counter()
    angles = rt.servo_angles(smap, poses)
    per_frame = (time.perf_counter() - t) / len(poses)
    print(f"retarget: {per_frame * 1e6:.0f} us/frame")

    t = time.perf_counter()
    for a in angles:
        robot.penetrations(robot.qpos_from_map(smap, a))
    print(f"self-penetration check: {(time.perf_counter() - t) / len(angles) * 1e6:.0f} us/frame")

    bus = MockBus.from_servo_map(smap)
    with DynamixelDriver(smap, bus) as drv:
        t = time.perf_counter()
        report = drv.play(angles[:250], fps=50.0, settle=False)
        wall = time.perf_counter() - t
    print(f"stream: {report.cycles} cycles, {wall / report.cycles * 1e3:.2f} ms host time/cycle "
          f"(simulated bus time {report.duration / report.cycles * 1e3:.1f} ms/cycle)")


if __name__ == "__main__":
    main()
