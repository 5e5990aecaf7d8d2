"""Body and object polygon curves (paper section 4.2, Fig. 4).

The character is described by 5 open polylines through joint positions: head+torso, right
arm, left arm, right leg, left leg. The limb curves start at the shoulder and hip joints,
not at the clavicle or pelvis, so no limb curve shares a vertex with the torso curve: the
Gauss integrand is singular where two curves touch, and a shared vertex would make the
GLI of that pair depend on the discretization instead of the posture.

Objects carry their own curves as named sites in their MJCF: ``<object>_curve<K>_<I>``
is vertex I of curve K (both counted from 0), e.g. ``chair_curve3_1``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from .character import Character
from .errors import ModelError
from .gli import GLIPlan

#: The paper's 5 body curves, as point names of :class:`~topoik_robot.character.Character`.
BODY_CURVES: dict[str, tuple[str, ...]] = {
    "torso": ("body:root", "upperback", "thorax", "lowerneck", "upperneck", "body:head", "head"),
    "rarm": ("rhumerus", "rradius", "rwrist", "body:rhand", "rhand"),
    "larm": ("lhumerus", "lradius", "lwrist", "body:lhand", "lhand"),
    "rleg": ("rfemur", "rtibia", "body:rfoot", "body:rtoes", "rtoes_tip"),
    "lleg": ("lfemur", "ltibia", "body:lfoot", "body:ltoes", "ltoes_tip"),
}

_SITE = re.compile(r"^(?P<obj>\w+?)_curve(?P<k>\d+)_(?P<i>\d+)$")


@dataclass(frozen=True)
class BodyCurves:
    """The body curves of a character: which points, and the GLI plan over them."""

    character: Character
    names: tuple[str, ...] = tuple(BODY_CURVES)

    @cached_property
    def point_indices(self) -> np.ndarray:
        """Indices into ``Character.points`` of every curve vertex, curves concatenated."""
        return np.array([self.character.point_index(p)
                         for c in self.names for p in BODY_CURVES[c]])

    @cached_property
    def curves(self) -> list[list[int]]:
        """Each curve as indices into the concatenated vertex array."""
        out, start = [], 0
        for c in self.names:
            n = len(BODY_CURVES[c])
            out.append(list(range(start, start + n)))
            start += n
        return out

    @cached_property
    def plan(self) -> GLIPlan:
        """GLI plan of the 10 body-curve pairs."""
        return GLIPlan(self.curves)

    @cached_property
    def point_curves(self) -> list[list[int]]:
        """Each curve as indices into ``Character.points`` itself."""
        return [self.point_indices[c].tolist() for c in self.curves]

    @cached_property
    def point_plan(self) -> GLIPlan:
        """:attr:`plan` over the character points (P, 3) directly: the same values, and a
        derivative w.r.t. every point with no gather or scatter (the solver's per-frame
        use)."""
        return GLIPlan(self.point_curves)

    @property
    def pair_names(self) -> list[str]:
        return [f"{self.names[i]}-{self.names[j]}" for i, j in self.plan.pairs]

    def vertices(self, points: np.ndarray) -> np.ndarray:
        """Curve vertices from character points: (..., P, 3) -> (..., V, 3)."""
        return points[..., self.point_indices, :]

    def gli_vector(self, points: np.ndarray) -> np.ndarray:
        """GLI vector (..., 10) of character points (..., P, 3)."""
        return self.plan.value(self.vertices(points))


def object_curves(model: mujoco.MjModel) -> dict[str, list[np.ndarray]]:
    """Object curves defined by sites ``<object>_curve<K>_<I>``: {object: [curve (V, 3)]}.

    Positions are world coordinates at the model's rest configuration (objects are static).
    """
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    found: dict[str, dict[int, dict[int, np.ndarray]]] = {}
    for s in range(model.nsite):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s) or ""
        m = _SITE.match(name)
        if m:
            found.setdefault(m["obj"], {}).setdefault(int(m["k"]), {})[int(m["i"])] = \
                d.site_xpos[s].copy()
    out: dict[str, list[np.ndarray]] = {}
    for obj, curves in found.items():
        ordered = []
        for k in range(len(curves)):
            if k not in curves:
                raise ModelError(f"object {obj!r}: curve {k} missing (curves must be numbered 0..)")
            verts = curves[k]
            if sorted(verts) != list(range(len(verts))) or len(verts) < 2:
                raise ModelError(f"object {obj!r}: curve {k} needs vertices 0..n-1, n >= 2")
            ordered.append(np.array([verts[i] for i in range(len(verts))]))
        out[obj] = ordered
    return out


@dataclass(frozen=True)
class InteractionCurves:
    """Character-vs-object curve pairs (paper 4.3): 5 body curves x n object curves.

    The GLI plan works on the body-curve vertices followed by the (static) object vertices.
    """

    body: BodyCurves
    object_vertices: tuple[np.ndarray, ...]  # one (V, 3) array per object curve, world frame

    @cached_property
    def object_points(self) -> np.ndarray:
        """All object curve vertices, curves concatenated: (V_obj, 3), world frame."""
        return np.concatenate(self.object_vertices, axis=0)

    def _object_curves(self, start: int) -> list[list[int]]:
        """Each object curve as indices into a points array whose object vertices begin at
        ``start``."""
        out = []
        for v in self.object_vertices:
            out.append(list(range(start, start + len(v))))
            start += len(v)
        return out

    @cached_property
    def plan(self) -> GLIPlan:
        return GLIPlan(self.body.curves, self._object_curves(int(self.body.point_indices.size)))

    @cached_property
    def point_plan(self) -> GLIPlan:
        """:attr:`plan` over the character points followed by :attr:`object_points`,
        (P + V_obj, 3): the same values, the derivative w.r.t. the points directly."""
        return GLIPlan(self.body.point_curves, self._object_curves(self.body.character.n_points))

    @property
    def n_values(self) -> int:
        return self.plan.n_pairs

    def all_vertices(self, points: np.ndarray) -> np.ndarray:
        """Body vertices then object vertices: (..., P, 3) -> (..., V_body + V_obj, 3)."""
        body = self.body.vertices(points)
        obj = np.broadcast_to(self.object_points, body.shape[:-2] + self.object_points.shape)
        return np.concatenate([body, obj], axis=-2)

    def gli_vector(self, points: np.ndarray) -> np.ndarray:
        """Interaction GLI (..., 5 * n_object_curves) of character points (..., P, 3)."""
        return self.plan.value(self.all_vertices(points))

    @classmethod
    def from_model(cls, body: BodyCurves, model: mujoco.MjModel, obj: str) -> InteractionCurves:
        curves = object_curves(model)
        if obj not in curves:
            raise ModelError(f"scene has no curves for object {obj!r} (sites {obj}_curve<K>_<I>)")
        return cls(body=body, object_vertices=tuple(curves[obj]))
