"""Contact constraints: the signed distance of every near geom pair and its Jacobian.

MuJoCo's own collision detection does the geometry. A private copy of the scene's model
runs it with a margin, so every pair closer than ``margin`` (metres) is reported with its
signed distance ``d`` (negative: penetration) and normal ``n``; MuJoCo's broadphase culls
the rest. With frictionless (condim 1) contacts, MuJoCo's constraint Jacobian row of a
contact is exactly ``n^T (J_2 - J_1)`` at the two witness points, so each near pair
becomes one linear inequality in the velocity step ``dq`` (nv,):

    d + n^T (J_2 - J_1) dq >= d_min

Which pairs can collide is the model's business, written once in the humanoid's MJCF:
parent-child bodies are filtered by MuJoCo, and the ``<contact><exclude>`` list there names
the neighbouring parts that always touch (hips and pelvis, shoulders and chest, ...). The
audit (:mod:`topoik_robot.audit`) reads the same model but never this module.

Three kinds of pair get their own clearance ``d_min``: ``self`` (two character parts),
``object`` (the character against a chair or ladder) and ``floor`` (against a plane).

:func:`resolve_contacts` projects a posture of any free-root model (the humanoid in a
scene, the servo humanoid) to the nearest posture that keeps every clearance: the
full-space refinement of :mod:`topoik_robot.refine` with the posture itself as the prior.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .errors import ModelError, PoseError
from .kinematics import Kinematics
from .refine import FullSpaceRefinement
from .scenes import scene_path

SELF, OBJECT, FLOOR = 0, 1, 2
KINDS = ("self", "object", "floor")


@dataclass(frozen=True)
class ContactRows:
    """The near pairs of one pose, one row each (m rows).

    ``distance`` (m,) signed distance, metres; ``jacobian`` (m, nv) its derivative w.r.t.
    ``qvel``; ``clearance`` (m,) the required distance d_min of each row; ``geoms`` (m, 2)
    geom ids; ``kind`` (m,) SELF, OBJECT or FLOOR.
    """

    distance: np.ndarray
    jacobian: np.ndarray
    clearance: np.ndarray
    geoms: np.ndarray
    kind: np.ndarray

    def __len__(self) -> int:
        return int(self.distance.size)

    @property
    def slack(self) -> np.ndarray:
        """``d - d_min`` (m,): negative where a row is violated."""
        return self.distance - self.clearance

    @property
    def min_distance(self) -> float:
        """The smallest signed distance (m) of a near pair; ``inf`` when none is near."""
        return float(self.distance.min()) if self.distance.size else float("inf")

    def moved(self, change: np.ndarray) -> ContactRows:
        """The same rows with their distances changed by ``change`` (m,), metres: the
        linear prediction after a step ``dq`` is ``rows.moved(rows.jacobian @ dq)``."""
        return ContactRows(self.distance + change, self.jacobian, self.clearance, self.geoms,
                           self.kind)

    @property
    def min_slack(self) -> float:
        return float(self.slack.min()) if self.distance.size else float("inf")


class ContactConstraints:
    """Near-pair inequalities of a MuJoCo model (a scene name, an MJCF path or an MjModel).

    ``margin``: pairs closer than this are reported (m); it bounds how far a pair may
    approach in one linearized step unseen, so it should exceed a frame's motion.
    ``clearance``: d_min of self pairs (m); ``object_clearance``: d_min against objects
    (m; default ``clearance``); ``floor_clearance``: d_min against planes (m; a foot
    resting on the floor is contact, not penetration).
    The model's qpos must be the character's: objects are static (welded to the world).
    """

    def __init__(self, model: mujoco.MjModel | str | Path, *, margin: float = 0.05,
                 clearance: float = 0.002, object_clearance: float | None = None,
                 floor_clearance: float = 0.0) -> None:
        if object_clearance is None:
            object_clearance = clearance
        for name, value in (("margin", margin), ("clearance", clearance),
                            ("object_clearance", object_clearance),
                            ("floor_clearance", floor_clearance)):
            if not np.isfinite(value):
                raise ModelError(f"{name} must be finite, got {value!r}")
        if margin <= max(clearance, object_clearance, floor_clearance, 0.0):
            raise ModelError(f"margin ({margin} m) must exceed the clearances")
        if isinstance(model, mujoco.MjModel):
            m = copy.copy(model)  # the margins and options below must not leak to the caller
        else:
            path = scene_path(model)
            try:
                m = mujoco.MjModel.from_xml_path(str(path))
            except ValueError as exc:
                raise ModelError(f"cannot load scene {path}: {exc}") from exc
        m.geom_margin[:] = margin
        m.geom_gap[:] = 0.0
        m.geom_condim[:] = 1  # one frictionless row per contact: the normal only
        m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        # The mid-phase (per-body geom BVH) tests geom boxes without their margins, so a
        # body with several geoms (a foot: heel and forefoot) would go unseen until it
        # touched; the broadphase alone honours the margin.
        m.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_LIMIT
                               | mujoco.mjtDisableBit.mjDSBL_EQUALITY
                               | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
                               | mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
        self.model = m
        self.data = mujoco.MjData(m)
        self._kinematics: Kinematics | None = None
        self._projections: dict[tuple, FullSpaceRefinement] = {}
        self.margin = float(margin)
        self.clearance = float(clearance)
        self.floor_clearance = float(floor_clearance)
        self.object_clearance = float(object_clearance)
        self.nq, self.nv = int(m.nq), int(m.nv)
        moving = (m.body_weldid != 0)[m.geom_bodyid]
        plane = m.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
        #: kind of every geom pair, (ngeom, ngeom): SELF, OBJECT or FLOOR
        self.kind_table = np.where(moving[:, None] & moving[None, :], SELF,
                                   np.where(plane[:, None] | plane[None, :], FLOOR, OBJECT))
        self._d_min = np.array([self.clearance, self.object_clearance, self.floor_clearance])
        self.geom_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
                           for g in range(m.ngeom)]

    def compute(self, qpos: np.ndarray) -> ContactRows:
        """The near pairs of pose ``qpos`` (nq,) with their distances and Jacobians."""
        q = np.asarray(qpos, dtype=float)
        if q.shape != (self.nq,) or not math.isfinite(float(q.sum())):
            raise PoseError(f"contact constraints need a finite qpos of length {self.nq}")
        m, d = self.model, self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)  # the constraint Jacobian reads cdof and subtree_com
        mujoco.mj_collision(m, d)
        mujoco.mj_makeConstraint(m, d)
        con = d.contact
        dist = con.dist
        # MuJoCo versions combine two geoms' margins differently (max or sum): keep the
        # pairs within this object's margin, whichever rule found them
        near = dist < self.margin
        geoms = con.geom[near]
        kind = self.kind_table[geoms[:, 0], geoms[:, 1]]
        # with limits, equalities and friction disabled, the rows are the contacts in order
        jac = d.efc_J.reshape(-1, self.nv)[con.efc_address[near]]
        return ContactRows(distance=dist[near], jacobian=jac, clearance=self._d_min[kind],
                           geoms=geoms, kind=kind)

    @property
    def kinematics(self) -> Kinematics:
        """Points and Jacobians of this model (built once: a projection per imported frame
        should not pay for it every time)."""
        if self._kinematics is None:
            self._kinematics = Kinematics(self.model)
        return self._kinematics

    def projection(self, keep: tuple[tuple[str, float], ...], iterations: int
                   ) -> FullSpaceRefinement:
        """The refinement :func:`resolve_contacts` runs, for point weights ``keep`` ((name,
        weight) pairs) and ``iterations``: built once per setting, not once per posture."""
        key = (keep, iterations)
        if key not in self._projections:
            kin = self.kinematics
            names = np.array(kin.point_names)
            weights = np.ones(kin.point_body.size)
            for name, w in keep:  # a body and its end-effector site may share a name
                weights[names == name] = float(w)
            # several solves after the posture comes clear, so that a linear step that
            # overshot is pulled back: touching ends touching
            self._projections[key] = FullSpaceRefinement(
                kin, self, iterations=iterations, min_iterations=3,
                point_weights=weights)
        return self._projections[key]

    def pair_names(self, geoms: np.ndarray) -> list[str]:
        """``geom1-geom2`` names of geom id pairs (K, 2), e.g. ``rows.geoms``."""
        return [f"{self.geom_names[a]}-{self.geom_names[b]}" for a, b in geoms]


@dataclass
class ResolveResult:
    """The outcome of :func:`resolve_contacts`.

    ``qpos`` (nq,) the resolved posture; ``moved``: it differs from the input; ``ok``: every
    near pair is at least at its clearance (within ``active_tol``) and the displacement is
    within ``max_displacement``; ``displacement``: the largest point displacement (m);
    ``min_distance``: the smallest signed distance of a near pair (m).
    """

    qpos: np.ndarray
    moved: bool
    ok: bool
    displacement: float
    min_distance: float


#: Points a resolution keeps closest to where they were: the root and the end effectors.
KEEP_DEFAULT = {"root": 10.0, "lhand": 10.0, "rhand": 10.0, "lfoot": 10.0, "rfoot": 10.0}


def resolve_contacts(constraints: ContactConstraints, qpos: np.ndarray, *,
                     keep: dict[str, float] | None = None, max_displacement: float = 0.05,
                     iterations: int = 10) -> ResolveResult:
    """Project ``qpos`` (nq,) to the nearest posture whose near pairs all keep their
    clearance, within the joint ranges.

    "Nearest" is in metres of point displacement (every body origin and site), with the
    points named in ``keep`` (default :data:`KEEP_DEFAULT`, names of bodies or sites of
    ``constraints.model``) weighted more. Touching stays touching: with a clearance of 0 a
    pair that penetrates ends at distance ~0. Postures that need no change come back at
    once, unchanged.
    """
    refine = constraints.projection(tuple(sorted((KEEP_DEFAULT if keep is None else keep).items())),
                                    int(iterations))
    q0 = np.asarray(qpos, dtype=float)
    result = refine.solve(q0, q0, np.zeros(0, dtype=int), np.zeros((0, 3)))
    if result.iterations == 0:  # clean already: the refinement's own check said so
        return ResolveResult(qpos=q0, moved=False, ok=True, displacement=0.0,
                             min_distance=result.min_distance)
    q = result.qpos
    # the final check is exact: the rows measured at q, never the last step's prediction
    rows = result.measured_rows if result.measured_rows is not None else constraints.compute(q)
    kin = constraints.kinematics
    displacement = float(np.linalg.norm(kin.forward(q) - kin.forward(q0), axis=1).max())
    ok = rows.min_slack >= -refine.slack_tol and displacement <= max_displacement
    return ResolveResult(qpos=q, moved=True, ok=bool(ok), displacement=displacement,
                         min_distance=rows.min_distance)
