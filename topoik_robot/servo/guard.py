"""The one check of everything a driver streams: limits, speed and self-contact of each pose.

:class:`PoseGuard` is called by :class:`~topoik_robot.servo.driver.DynamixelDriver` on every
pose it is about to send (the safe-start approach, the interpolated stream and the final
hold alike), and on the whole planned stream before torque goes on, so a motion is refused
before the robot moves rather than half-way.
"""

from __future__ import annotations

import numpy as np

from .errors import ServoCollisionError, ServoError
from .robot_model import ServoHumanoid
from .servo_map import ServoMap

DEFAULT_COLLISION_TOLERANCE = 0.0  # m of self-penetration that stops a stream: any


class PoseGuard:
    """Checks joint-angle poses (S,) of ``servo_map`` before they are sent.

    ``robot`` is the robot MJCF (default: the map's ``[robot] model``; None when the map
    has none, then only limits and speed are checked). ``tolerance`` is the penetration
    depth (metres) that counts as a collision; ``allow_collisions`` turns that check off.
    """

    def __init__(self, servo_map: ServoMap, robot: ServoHumanoid | None = None, *,
                 tolerance: float = DEFAULT_COLLISION_TOLERANCE,
                 allow_collisions: bool = False) -> None:
        if not (np.isfinite(tolerance) and tolerance >= 0):
            raise ServoError(f"collision tolerance must be >= 0 m, got {tolerance}")
        self.map = servo_map
        if robot is None and servo_map.model_path is not None and not allow_collisions:
            robot = ServoHumanoid(servo_map.model_path)
        self.robot = None if allow_collisions else robot
        self.tolerance = float(tolerance)
        self.checked = 0

    def check(self, angles: np.ndarray, *, previous: np.ndarray | None = None,
              dt: float | None = None, what: str = "pose") -> None:
        """Raise unless ``angles`` are finite, inside the limits, reachable from ``previous``
        within ``dt`` seconds at the velocity limits, and free of self-penetration."""
        a = np.asarray(angles, dtype=float)
        m = self.map
        if a.shape != (len(m),) or not np.all(np.isfinite(a)):
            raise ServoError(f"{what}: joint angles must be {len(m)} finite values, got "
                             f"{a.shape}")
        out = np.flatnonzero((a < m.lower - 1e-9) | (a > m.upper + 1e-9))
        if out.size:
            s = m.servos[out[0]]
            raise ServoError(f"{what}: {s.label} at {np.degrees(a[out[0]]):.1f} deg is outside "
                             f"its limits [{np.degrees(s.min):.1f}, {np.degrees(s.max):.1f}]")
        if previous is not None and dt is not None:
            fast = np.flatnonzero(np.abs(a - previous) > m.velocity_limits * dt * 1.001 + 1e-9)
            if fast.size:
                s = m.servos[fast[0]]
                raise ServoError(f"{what}: {s.label} would move "
                                 f"{abs(a[fast[0]] - previous[fast[0]]) / dt:.2f} rad/s, over "
                                 f"its velocity limit {s.velocity_limit:g} rad/s")
        if self.robot is not None:
            pens = self.robot.penetrations(self.robot.qpos_from_map(m, a), self.tolerance)
            if pens:
                worst = max(pens, key=lambda c: c.depth)
                raise ServoCollisionError(
                    f"{what} self-penetrates: {worst.geom1} / {worst.geom2} by "
                    f"{worst.depth * 1000:.0f} mm on the servo model; refusing to send it")
        self.checked += 1

    def check_path(self, poses: np.ndarray, what: str = "motion") -> None:
        """Check every pose (T, S) of a planned stream (no speed check: see the driver)."""
        for i, a in enumerate(np.asarray(poses, dtype=float)):
            self.check(a, what=f"{what} sample {i}")
