"""Pictures and plots of audited motions: key frames with colliding bodies in red, and
penetration depth over time.

Key frames follow the paper's figures (Figs. 6-8): the topology-aware result in purple,
the CH05 baseline in yellow, body parts in a penetrating contact in red, the dragged and
held joints' targets as green spheres. Each method is rendered on its own with the same
camera and the pictures are put side by side.

Offscreen rendering uses :class:`mujoco.Renderer`. Headless machines need an EGL or
OSMesa GL backend: importing :mod:`topoik_robot` sets ``MUJOCO_GL=egl`` when there is no
display and the variable is unset. A machine where no backend works raises
:class:`RenderError` with a clear message.
Plots need matplotlib (the ``viz`` extra); PNG files are written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ._atomic import atomic_write
from .audit import AuditReport, ContactAudit
from .errors import RenderError

RGBA = tuple[float, float, float, float]  # colour, each 0-1


@dataclass(frozen=True)
class MethodStyle:
    """How pictures, plots and tables show a method (colours as in the paper's figures)."""

    colour: RGBA  # the character in pictures
    label: str  # pictures and plot legends
    short: str  # the rows of Table 2
    line: RGBA | None = None  # plot line, when the picture colour reads badly on white


#: Every method of :data:`topoik_robot.solver.SOLVERS`, keyed by its name.
METHOD_STYLES: dict[str, MethodStyle] = {
    "topology": MethodStyle((0.56, 0.36, 0.78, 1.0), "topology-aware + contacts (ours)", "ours"),
    "kinematic": MethodStyle((0.93, 0.78, 0.18, 1.0), "CH05 + contacts", "CH05+contacts",
                             line=(0.85, 0.62, 0.0, 1.0)),
    # lighter: the published methods, without contacts
    "topology-paper": MethodStyle((0.72, 0.58, 0.88, 1.0), "topology-aware, as published",
                                  "ours (paper)"),
    "kinematic-paper": MethodStyle((0.96, 0.87, 0.50, 1.0), "CH05, as published",
                                   "CH05 (paper)"),
}


def method_style(method: str) -> MethodStyle:
    """The style of ``method``; a method without one is grey and labelled by its name."""
    return METHOD_STYLES.get(method, MethodStyle((0.5, 0.5, 0.5, 1.0), method, method))


COLLISION_RGBA = (0.95, 0.05, 0.05, 1.0)
TARGET_RGBA = (0.1, 0.85, 0.2, 0.85)
PATH_RGBA = (0.1, 0.7, 0.2, 0.9)
PATH_RADIUS = 0.006  # m: the drawn target path


@dataclass
class Camera:
    """A free camera: looks at ``lookat`` (m) from ``distance`` (m), ``azimuth`` and
    ``elevation`` in degrees (MuJoCo conventions; azimuth 0 looks along +x)."""

    lookat: tuple[float, float, float] | None = None  # None: the character's root
    distance: float = 3.0
    azimuth: float = 150.0
    elevation: float = -15.0

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Camera position (3,) and unit forward, right, up vectors (MuJoCo's free camera:
        forward = (cos el cos az, cos el sin az, sin el), the eye ``distance`` behind
        ``lookat``). Needs a ``lookat``."""
        az, el = np.deg2rad(self.azimuth), np.deg2rad(self.elevation)
        fwd = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        return np.asarray(self.lookat, dtype=float) - self.distance * fwd, fwd, right, up


@dataclass
class Interest:
    """A point a picture must show (m): it counts as seen when its pixel shows one of the
    ``bodies`` (or, with ``free``, no character part or object at all: a target in the air)."""

    position: np.ndarray
    bodies: frozenset[str]
    weight: float = 1.0
    free: bool = False


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A :class:`mujoco.Renderer`, or :class:`RenderError` saying why none can be made."""
    height = min(int(height), int(model.vis.global_.offheight))
    width = min(int(width), int(model.vis.global_.offwidth))
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # GL failures come in many types
        raise RenderError(
            f"offscreen rendering failed (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {exc}. "
            "A headless machine needs EGL (MUJOCO_GL=egl) or OSMesa (MUJOCO_GL=osmesa)."
        ) from exc


class SceneRenderer:
    """Renders character poses in an audit scene with per-body colours.

    ``scene``: a :class:`~topoik_robot.audit.ContactAudit` or a scene name/path. Pictures
    are (height, width, 3) uint8 arrays.
    """

    def __init__(self, scene: ContactAudit | str | Path, width: int = 480, height: int = 480,
                 camera: Camera | None = None) -> None:
        audit = scene if isinstance(scene, ContactAudit) else ContactAudit(scene)
        self.audit = audit
        # A private copy: colours are changed per picture.
        self.model = mujoco.MjModel.from_xml_path(str(audit.path))
        self.data = mujoco.MjData(self.model)
        self.camera = camera or Camera()
        self._renderer = make_renderer(self.model, height, width)
        m = self.model
        self._base_rgba = m.geom_rgba.copy()
        self._char_geom = np.array([audit.character_body[m.geom_bodyid[g]] for g in range(m.ngeom)])
        self._body_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) or ""
                            for i in range(m.nbody)]

    @property
    def size(self) -> tuple[int, int]:
        return self._renderer.height, self._renderer.width

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def geom_mask(self, bodies: Iterable[str]) -> np.ndarray:
        """Boolean (ngeom,) mask of the character geoms of the named bodies."""
        names = set(bodies)
        m = self.model
        return np.array([self._char_geom[g] and self._body_names[m.geom_bodyid[g]] in names
                         for g in range(m.ngeom)], dtype=bool)

    def _mjv_camera(self, pose: np.ndarray) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        c = self.camera
        look = np.asarray(c.lookat if c.lookat is not None else
                          (pose[0], pose[1], max(float(pose[2]) - 0.1, 0.5)), dtype=float)
        cam.lookat[:] = look
        cam.distance = c.distance
        cam.azimuth = c.azimuth
        cam.elevation = c.elevation
        return cam

    def project(self, points: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) as (column, row) of world points (N, 3) in the pictures
        of ``pose``; points behind the camera get NaN."""
        cam = self._mjv_camera(pose)
        c = Camera(lookat=tuple(cam.lookat), distance=cam.distance, azimuth=cam.azimuth,
                   elevation=cam.elevation)
        eye, fwd, right, up = c.frame()
        h, w = self.size
        f = 0.5 * h / np.tan(np.deg2rad(0.5 * self.model.vis.global_.fovy))
        rel = np.atleast_2d(np.asarray(points, dtype=float)) - eye
        z = rel @ fwd
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack([0.5 * w + f * (rel @ right) / z, 0.5 * h - f * (rel @ up) / z], axis=1)
        uv[z <= 1e-6] = np.nan
        return uv

    def seen(self, pose: np.ndarray, interests: Sequence[Interest]) -> np.ndarray:
        """Per interest: is it in the picture of ``pose`` and not hidden behind something?"""
        if not interests:
            return np.zeros(0, dtype=bool)
        ids = self.render(pose, segmentation=True)
        h, w = ids.shape
        uv = self.project(np.array([i.position for i in interests]), pose)
        out = np.zeros(len(interests), dtype=bool)
        m = self.model
        for k, (it, (u, v)) in enumerate(zip(interests, uv, strict=True)):
            if not (np.isfinite(u) and 0 <= u < w and 0 <= v < h):
                continue
            g = int(ids[int(v), int(u)])
            if g < 0 or m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
                out[k] = it.free
            else:
                out[k] = self._body_names[m.geom_bodyid[g]] in it.bodies
        return out

    def render(self, pose: np.ndarray, colour: Sequence[float] = METHOD_STYLES["topology"].colour,
               red_bodies: Iterable[str] = (),
               targets: Iterable[Sequence[float] | np.ndarray] = (),
               segmentation: bool = False, paths: Iterable[np.ndarray] = ()) -> np.ndarray:
        """Picture of one pose: character in ``colour``, ``red_bodies`` in red, targets as
        green spheres, ``paths`` ((T, 3) target paths, m) as thin green lines. With
        ``segmentation`` returns the (H, W) geom id per pixel instead (-1 for background
        and decorations)."""
        pose = self.audit._check_pose(pose)
        m, d = self.model, self.data
        rgba = self._base_rgba.copy()
        rgba[self._char_geom] = colour
        rgba[self.geom_mask(red_bodies)] = COLLISION_RGBA
        m.geom_rgba[:] = rgba
        d.qpos[:] = pose
        mujoco.mj_kinematics(m, d)
        r = self._renderer
        r.update_scene(d, camera=self._mjv_camera(pose))
        scn = r.scene
        for t in targets:
            if scn.ngeom >= scn.maxgeom:
                break
            mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                                np.array([0.03, 0, 0]), np.asarray(t, dtype=float),
                                np.eye(3).ravel(), np.array(TARGET_RGBA, dtype=np.float32))
            scn.geoms[scn.ngeom].segid = -1
            scn.ngeom += 1
        for path in paths:
            _add_polyline(scn, np.asarray(path, dtype=float), PATH_RGBA, PATH_RADIUS)
        if segmentation:
            r.enable_segmentation_rendering()
            try:
                seg = r.render()
            finally:
                r.disable_segmentation_rendering()
            ids = seg[..., 0].astype(int)
            ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
            return ids
        return r.render().copy()


def _add_polyline(scn: mujoco.MjvScene, path: np.ndarray, rgba: Sequence[float],
                  radius: float, max_segments: int = 60) -> None:
    """Append a (T, 3) path to a scene as thin capsules (decorations: segid -1)."""
    idx = np.unique(np.linspace(0, len(path) - 1, min(len(path), max_segments + 1)).astype(int))
    colour = np.array(rgba, dtype=np.float32)
    for a, b in zip(path[idx[:-1]], path[idx[1:]], strict=True):
        if scn.ngeom >= scn.maxgeom or np.linalg.norm(b - a) < 1e-6:
            continue
        g = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                            np.eye(3).ravel(), colour)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, radius, a, b)
        g.segid = -1
        scn.ngeom += 1


def choose_camera(renderer: SceneRenderer, views: Sequence[tuple[np.ndarray, Sequence[Interest]]],
                  base: Camera | None = None, azimuths: Iterable[float] | None = None,
                  fit: np.ndarray | None = None, probe_size: int = 128) -> Camera:
    """The camera that shows the most of what matters in every view.

    ``views``: (pose, interests) pairs, e.g. each key frame's pose with the dragged joint,
    its target and the frame's worst contact. Each candidate azimuth (``base`` elevation;
    default every 30 degrees) is scored by the weights of the interests seen (not hidden
    behind the body or an object; segmentation pictures); ties go to the azimuth nearest
    ``base.azimuth``. ``fit`` (N, 3): points the picture must frame, which set ``lookat``
    (their box's centre) and ``distance`` (so the box fills about 85 % of the height).
    The visibility pictures are ``probe_size`` pixels square (small: 12 x views of them).
    """
    base = base or Camera()
    cam = Camera(lookat=base.lookat, distance=base.distance, azimuth=base.azimuth,
                 elevation=base.elevation)
    if fit is not None and len(fit):
        lo, hi = np.min(fit, axis=0), np.max(fit, axis=0)
        mid = 0.5 * (lo + hi)
        cam.lookat = (float(mid[0]), float(mid[1]), float(mid[2]))
        half = 0.5 * float(max(hi[2] - lo[2], np.linalg.norm(hi[:2] - lo[:2])))
        tan = np.tan(np.deg2rad(0.5 * renderer.model.vis.global_.fovy))
        cam.distance = float(max(half / (0.85 * tan) + 0.3, 1.0))
    candidates = list(azimuths) if azimuths is not None else list(np.arange(0.0, 360.0, 30.0))
    best: tuple[float, float] | None = None
    with SceneRenderer(renderer.audit, width=probe_size, height=probe_size) as probe:
        for az in candidates:
            probe.camera = Camera(lookat=cam.lookat, distance=cam.distance, azimuth=float(az),
                                  elevation=cam.elevation)
            score = sum(float(np.dot([i.weight for i in its], probe.seen(pose, its)))
                        for pose, its in views if its)
            turn = abs((az - base.azimuth + 180.0) % 360.0 - 180.0)
            if best is None or (score, -turn) > (best[0], -best[1]):
                best, cam.azimuth = (score, turn), float(az)
    return cam


def red_mask(image: np.ndarray) -> np.ndarray:
    """Pixels (H, W) shaded in the collision red (works under MuJoCo's lighting)."""
    img = image.astype(float)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 90) & (r > 2.2 * g) & (r > 2.2 * b)


def colliding_bodies(report: AuditReport, kinds: Sequence[str] = ("self", "object")) -> set[str]:
    """Bodies of a report's penetrations of the given kinds (character and object bodies)."""
    return {b for p in report.penetrations if p.kind in kinds for b in (p.body1, p.body2)}


# ----------------------------------------------------------------------------- images
def _require_pil():
    try:
        from PIL import Image, ImageDraw
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise RenderError("pictures need pillow: pip install 'topoik-robot[viz]'") from exc
    return Image, ImageDraw


def side_by_side(images: Sequence[np.ndarray], labels: Sequence[str] = (),
                 gap: int = 6) -> np.ndarray:
    """Pictures (H, W, 3) next to each other with an optional caption on each."""
    Image, ImageDraw = _require_pil()
    h = max(i.shape[0] for i in images)
    w = sum(i.shape[1] for i in images) + gap * (len(images) - 1)
    canvas = Image.new("RGB", (w, h), (255, 255, 255))
    x = 0
    draw = ImageDraw.Draw(canvas)
    for k, img in enumerate(images):
        canvas.paste(Image.fromarray(np.ascontiguousarray(img)), (x, 0))
        if k < len(labels) and labels[k]:
            draw.rectangle([x + 4, 4, x + 8 + 7 * len(labels[k]), 20], fill=(255, 255, 255))
            draw.text((x + 6, 6), labels[k], fill=(0, 0, 0))
        x += img.shape[1] + gap
    return np.asarray(canvas)


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 picture as PNG, atomically (temp file + os.replace)."""
    Image, _ = _require_pil()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda fh: Image.fromarray(np.ascontiguousarray(image))
                        .save(fh, format="PNG"))


def render_comparison(renderer: SceneRenderer, poses: Mapping[str, np.ndarray],
                      reports: Mapping[str, AuditReport], targets: Iterable[Sequence[float]] = (),
                      caption: str = "", paths: Iterable[np.ndarray] = ()) -> np.ndarray:
    """The methods' poses of one frame side by side, colliding bodies in red, targets as
    green spheres on their green ``paths``; each label gives the frame's max penetration."""
    target_points = [np.asarray(t, dtype=float) for t in targets]
    path_points = [np.asarray(p, dtype=float) for p in paths]
    images, labels = [], []
    for method, pose in poses.items():
        rep = reports.get(method)
        red = colliding_bodies(rep) if rep is not None else set()
        colour = method_style(method).colour
        images.append(renderer.render(pose, colour, red, target_points, paths=path_points))
        labels.append(caption + method_label(method, rep))
    return side_by_side(images, labels)


def method_label(method: str, report: AuditReport | None = None) -> str:
    """A picture's label: the method, and its max penetration when there is one
    ("CH05, as published, max penetration 53 mm")."""
    depth = (f", max penetration {1000 * report.max_depth:.0f} mm"
             if report is not None and not report.ok else "")
    return method_style(method).label + depth


# ----------------------------------------------------------------------------- plots
def plot_penetration(depths: Mapping[str, np.ndarray], path: str | Path, *, tolerance: float,
                     fps: float = 30.0, title: str = "") -> Path:
    """Penetration depth (self and object, mm) over time per method, as PNG (atomic).

    ``depths`` maps method -> (T,) per-frame maximum depth in metres (0 for clean frames).
    """
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise RenderError("plots need matplotlib: pip install 'topoik-robot[viz]'") from exc
    path = Path(path)
    # Constrained layout makes room for the legend outside the axes, off the curves.
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=100, layout="constrained")
    try:
        for method, series in depths.items():
            s = np.asarray(series, dtype=float)
            t = np.arange(s.size) / fps
            style = method_style(method)
            ax.plot(t, 1000 * s, color=style.line or style.colour, lw=1.6, label=style.label)
        ax.axhline(1000 * tolerance, color="k", ls="--", lw=0.8, label=f"tolerance {1000 * tolerance:g} mm")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("max penetration (mm)")
        ax.set_ylim(bottom=0)
        if title:
            ax.set_title(title)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
        ax.grid(alpha=0.3)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda fh: fig.savefig(fh, format="png"))
    finally:
        plt.close(fig)
    return path
