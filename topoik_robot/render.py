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

#: Colours (RGBA, 0-1) as in the paper's figures.
METHOD_COLOURS: dict[str, tuple[float, float, float, float]] = {
    "topology": (0.56, 0.36, 0.78, 1.0),  # purple: ours
    "kinematic": (0.93, 0.78, 0.18, 1.0),  # yellow: CH05
}
COLLISION_RGBA = (0.95, 0.05, 0.05, 1.0)
TARGET_RGBA = (0.1, 0.85, 0.2, 0.85)
METHOD_LABELS = {"topology": "topology-aware (ours)", "kinematic": "CH05 baseline"}


@dataclass
class Camera:
    """A free camera: looks at ``lookat`` (m) from ``distance`` (m), ``azimuth`` and
    ``elevation`` in degrees (MuJoCo conventions; azimuth 0 looks along +x)."""

    lookat: tuple[float, float, float] | None = None  # None: the character's root
    distance: float = 3.0
    azimuth: float = 150.0
    elevation: float = -15.0


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A :class:`mujoco.Renderer`, or :class:`RenderError` saying why none can be made."""
    height = min(int(height), int(model.vis.global_.offheight))
    width = min(int(width), int(model.vis.global_.offwidth))
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - GL failures come in many types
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

    def render(self, pose: np.ndarray, colour: Sequence[float] = METHOD_COLOURS["topology"],
               red_bodies: Iterable[str] = (), targets: Iterable[Sequence[float]] = (),
               segmentation: bool = False) -> np.ndarray:
        """Picture of one pose: character in ``colour``, ``red_bodies`` in red, targets as
        green spheres. With ``segmentation`` returns the (H, W) geom id per pixel instead
        (-1 for background and decorations)."""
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
                      caption: str = "") -> np.ndarray:
    """The methods' poses of one frame side by side, colliding bodies in red."""
    targets = [np.asarray(t, dtype=float) for t in targets]
    images, labels = [], []
    for method, pose in poses.items():
        rep = reports.get(method)
        red = colliding_bodies(rep) if rep is not None else set()
        colour = METHOD_COLOURS.get(method, (0.6, 0.6, 0.6, 1.0))
        images.append(renderer.render(pose, colour, red, targets))
        depth = f" {1000 * rep.max_depth:.0f} mm" if rep is not None and not rep.ok else ""
        labels.append(f"{caption}{METHOD_LABELS.get(method, method)}{depth}")
    return side_by_side(images, labels)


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
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=100)
    try:
        for method, series in depths.items():
            s = np.asarray(series, dtype=float)
            t = np.arange(s.size) / fps
            colour = METHOD_COLOURS.get(method, (0.4, 0.4, 0.4, 1.0))
            if method == "kinematic":
                colour = (0.85, 0.62, 0.0, 1.0)  # a darker yellow reads better on white
            ax.plot(t, 1000 * s, color=colour, lw=1.6, label=METHOD_LABELS.get(method, method))
        ax.axhline(1000 * tolerance, color="k", ls="--", lw=0.8, label=f"tolerance {1000 * tolerance:g} mm")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("max penetration (mm)")
        ax.set_ylim(bottom=0)
        if title:
            ax.set_title(title)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda fh: fig.savefig(fh, format="png"))
    finally:
        plt.close(fig)
    return path
