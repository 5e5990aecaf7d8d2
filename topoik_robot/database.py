"""The motion database (paper section 4): postures, their GLI vectors, provenance.

Each record: a posture (humanoid qpos), its body GLI vector (10 values, every pair of the 5
body curves) and, for an object scene, the character-object GLI vector (5 x n object
curves). For scene ``"basic"`` postures are normalized (root horizontal translation and
heading removed, :meth:`Character.normalize`); for ``"chair"`` and ``"ladder"`` they are
stored as given, relative to the object as placed in ``models/scene_<kind>.xml``.

Near-duplicate filtering (paper 4.1): two records are near-duplicates when the sum over
all joint positions (FK points: body origins and sites, metres) of the squared position
difference is below ``threshold`` (m^2). Records are visited in order and each kept record
removes every later record within that distance (a k-d tree ball query on the flattened
points, so the cost is about N log N, not N^2). :data:`DEFAULT_THRESHOLD` = 0.08 m^2 (an
RMS joint displacement of about 5 cm over the humanoid's 33 points) reduces the real CMU
clips of ``shared/data/cmu/asfamc`` subsampled to 30 fps 3.1x (8325 -> 2695 records), like
the paper's Table 1 (4539 -> 1400, 360 -> 170, 1034 -> 331, i.e. 2-3.2x). Measured
reductions at 30 fps: 0.02 -> 1.6x, 0.05 -> 2.4x, 0.08 -> 3.1x, 0.12 -> 4.1x, 0.2 -> 6.2x.

Files: :meth:`save` writes an ``.npz`` (no pickles: strings are fixed-width unicode
arrays) with a format version, the model's joint layout and the curve definitions;
:meth:`load` refuses files of another version or model with a :class:`DatabaseError`.
"""

from __future__ import annotations

import os
import sys
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from scipy.spatial import cKDTree

from ._atomic import atomic_write
from ._progress import progress as progress_bar
from .character import Character
from .curves import BODY_CURVES, BodyCurves, InteractionCurves, object_curves
from .errors import DatabaseError, ModelError, MotionFileError, PoseError

#: Version of the ``.npz`` layout written by :meth:`MotionDatabase.save` (2: adds
#: ``normalized``, provenance and import statistics).
FORMAT_VERSION = 2
#: Versions :meth:`MotionDatabase.load` reads.
READ_VERSIONS = (1, 2)
#: Near-duplicate threshold: sum over joint positions of squared differences, m^2.
DEFAULT_THRESHOLD = 0.08
#: Default frame step when importing mocap (CMU is 120 fps; 4 -> 30 fps).
DEFAULT_SUBSAMPLE = 4
#: Thresholds (m^2) for the embedded libraries, chosen so the filtered databases have about
#: the sizes of the paper's Table 2 experiments (basic 1400, chair 331, ladder 170). The
#: generated libraries sample their primitives densely, so they reduce more than mocap.
LIBRARY_THRESHOLD = {"basic": 0.017, "chair": 0.048, "ladder": 0.12}
_MAGIC = "topoik-motion-database"
SCENE_KINDS = ("basic", "chair", "ladder")


class _Default:
    def __repr__(self) -> str:
        return "DEFAULT"


DEFAULT: Any = _Default()


def is_normalized(character: Character, poses: np.ndarray, atol: float = 1e-6) -> bool:
    """Whether every pose (B, nq) already has its root's horizontal translation and heading
    removed, i.e. :meth:`Character.normalize` would not change it (``atol`` in m and in
    quaternion units). This reads the data, never the scene name."""
    q = np.atleast_2d(np.asarray(poses, dtype=float))
    return bool(q.size) and bool(np.allclose(character.normalize(q), q, rtol=0.0, atol=atol))


def filter_indices(points: np.ndarray, threshold: float) -> np.ndarray:
    """Indices (sorted) of the records kept by greedy keep-first near-duplicate removal.

    ``points`` (N, P, 3); a later record is dropped when the sum of squared joint-position
    differences to an earlier *kept* record is below ``threshold`` (m^2).
    """
    x = np.asarray(points, dtype=float).reshape(len(points), -1)
    n = x.shape[0]
    if threshold is None or threshold <= 0 or n < 2:
        return np.arange(n)
    tree = cKDTree(x)
    radius = float(np.sqrt(threshold))
    removed = np.zeros(n, dtype=bool)
    keep = []
    for i in range(n):
        if removed[i]:
            continue
        keep.append(i)
        near = tree.query_ball_point(x[i], radius, eps=0.0)
        removed[near] = True  # strict '<' vs '<=' is immaterial for real data
    return np.asarray(keep, dtype=int)


def _scene_object(scene: str | Path) -> tuple[str, Path | None]:
    """Scene label and MJCF path (None for "basic")."""
    if isinstance(scene, str) and scene in SCENE_KINDS:
        if scene == "basic":
            return scene, None
        from ._resources import data_path

        return scene, data_path("models", f"scene_{scene}.xml")
    path = Path(scene)
    if not path.is_file():
        raise DatabaseError(f"unknown scene {scene!r}; known: {', '.join(SCENE_KINDS)} "
                            "or an MJCF file with object curve sites")
    return str(scene), path


def _interaction_for(body: BodyCurves, scene: str | Path,
                     obj: str | None = None) -> InteractionCurves | None:
    label, path = _scene_object(scene)
    if path is None:
        return None
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise DatabaseError(f"cannot load scene {path}: {exc}") from exc
    try:
        curves = object_curves(model)
    except ModelError as exc:
        raise DatabaseError(f"{path}: {exc}") from exc
    if not curves:
        return None
    if obj is None:
        if label in curves:
            obj = label
        elif len(curves) == 1:
            obj = next(iter(curves))
        else:
            raise DatabaseError(f"{path}: several objects with curves ({', '.join(curves)}); "
                                "name one")
    if obj not in curves:
        raise DatabaseError(f"{path}: no curves for object {obj!r}")
    return InteractionCurves(body=body, object_vertices=tuple(curves[obj]))


class MotionDatabase:
    """Records of postures with GLI vectors and provenance. Build with the constructors.

    Attributes: ``poses`` (N, nq), ``gli`` (N, 10), ``object_gli`` (N, M) or None,
    ``points`` (N, P, 3) joint positions (m), ``sources`` (clip names), ``record_source``
    (N,) index into ``sources``, ``record_frame`` (N,) frame index in the clip, ``scene``,
    ``character``, ``curves`` (:class:`BodyCurves`), ``interaction``
    (:class:`InteractionCurves` or None).
    """

    def __init__(self, *, poses: np.ndarray, points: np.ndarray, gli: np.ndarray,
                 object_gli: np.ndarray | None, sources: list[str],
                 record_source: np.ndarray, record_frame: np.ndarray, scene: str,
                 character: Character, curves: BodyCurves,
                 interaction: InteractionCurves | None,
                 filter_threshold: float | None = None, normalized: bool | None = None,
                 provenance: dict[str, str] | None = None,
                 import_stats: dict[str, float] | None = None) -> None:
        if poses.shape[0] == 0:
            raise DatabaseError("empty motion database: no postures")
        #: True when every record has its root's horizontal translation and heading removed
        #: (:meth:`Character.normalize`); the solver then works in the normalized frame.
        self.normalized = is_normalized(character, poses) if normalized is None else bool(normalized)
        #: Where the records came from (e.g. library version, sha256 of the generator's
        #: inputs for a default database); str -> str, saved in the file.
        self.provenance = dict(provenance or {})
        #: Contact resolution of an import (see :meth:`from_mocap`): frames, moved, dropped,
        #: median_displacement_m, max_displacement_m; empty when not resolved.
        self.import_stats = dict(import_stats or {})
        self.poses = poses
        self.points = points
        self.gli = gli
        self.object_gli = object_gli
        self.sources = list(sources)
        self.record_source = record_source
        self.record_frame = record_frame
        self.scene = scene
        self.character = character
        self.curves = curves
        self.interaction = interaction
        self.filter_threshold = filter_threshold

    # ------------------------------------------------------------------ basics
    def __len__(self) -> int:
        return int(self.poses.shape[0])

    def __repr__(self) -> str:
        obj = "" if self.object_gli is None else f", object_gli {self.object_gli.shape[1]}"
        return (f"MotionDatabase({len(self)} records, scene {self.scene!r}, "
                f"{len(self.sources)} sources{obj})")

    @property
    def nq(self) -> int:
        return int(self.poses.shape[1])

    def source_of(self, i: int) -> tuple[str, int]:
        """(clip name, frame index) of record ``i``."""
        return self.sources[int(self.record_source[i])], int(self.record_frame[i])

    def records_between(self, i: int, frame: int) -> np.ndarray:
        """Indices of the records of record ``i``'s clip from its frame to ``frame`` (either
        way round, both ends included), in the order the clip plays them from ``i``: the
        kept samples of a recorded path."""
        start = int(self.record_frame[i])
        lo, hi = sorted((start, int(frame)))
        idx = np.flatnonzero((self.record_source == self.record_source[i])
                             & (self.record_frame >= lo) & (self.record_frame <= hi))
        idx = idx[np.argsort(self.record_frame[idx], kind="stable")]
        return idx[::-1] if frame < start else idx

    # ------------------------------------------------------------------ building
    @classmethod
    def from_poses(
        cls,
        poses: Any,
        character: Character | None = None,
        *,
        scene: str | Path = "basic",
        sources: Sequence[str] | None = None,
        record_source: Any = None,
        record_frame: Any = None,
        filter_threshold: float | None = DEFAULT,
        normalize: bool | None = None,
        object_name: str | None = None,
    ) -> MotionDatabase:
        """Build from poses (N, nq).

        ``normalize`` (None: True exactly when the scene has no object curves, so there is
        nothing the root's placement is relative to) removes the root's horizontal
        translation and heading; the result's :attr:`normalized` records it and is saved.
        ``scene`` is "basic", "chair", "ladder" or an MJCF path whose sites
        ``<object>_curve<K>_<I>`` define the object curves (``object_name`` picks one object
        if there are several). ``filter_threshold`` (m^2; None or 0: keep all) removes
        near-duplicates, see the module docstring.
        """
        char = character or Character()
        try:
            q = char.check_poses(np.atleast_2d(np.asarray(poses, dtype=float))
                                 if np.size(poses) else np.zeros((0, char.nq)))
        except PoseError as exc:
            raise DatabaseError(f"bad poses: {exc}") from exc
        except (TypeError, ValueError) as exc:
            raise DatabaseError(f"bad poses: {exc}") from exc
        n = q.shape[0]
        if n == 0:
            raise DatabaseError("empty motion database: no postures")
        label, _ = _scene_object(scene)
        body = BodyCurves(char)
        interaction = _interaction_for(body, scene, object_name)
        if normalize is None:
            normalize = interaction is None
        if normalize:
            q = char.normalize(q)
        if sources is None:
            sources = ["poses"]
        sources = [str(s) for s in sources]
        rs = np.zeros(n, dtype=np.int64) if record_source is None else \
            np.asarray(record_source, dtype=np.int64).reshape(-1)
        rf = np.arange(n, dtype=np.int64) if record_frame is None else \
            np.asarray(record_frame, dtype=np.int64).reshape(-1)
        if rs.shape != (n,) or rf.shape != (n,):
            raise DatabaseError(f"record_source/record_frame must have shape ({n},)")
        if rs.size and (rs.min() < 0 or rs.max() >= len(sources)):
            raise DatabaseError(f"record_source must index into {len(sources)} sources")
        threshold = DEFAULT_THRESHOLD if filter_threshold is DEFAULT else filter_threshold
        points = char.points_batch(q)
        if threshold:
            keep = filter_indices(points, float(threshold))
            q, points, rs, rf = q[keep], points[keep], rs[keep], rf[keep]
        gli = body.gli_vector(points)
        ogli = None if interaction is None else interaction.gli_vector(points)
        return cls(poses=q, points=points, gli=gli, object_gli=ogli, sources=sources,
                   record_source=rs, record_frame=rf, scene=label, character=char,
                   curves=body, interaction=interaction,
                   filter_threshold=float(threshold) if threshold else None,
                   normalized=bool(normalize))

    @classmethod
    def from_mocap(
        cls,
        paths: str | Path | Sequence[str | Path],
        character: Character | None = None,
        *,
        subsample: int = DEFAULT_SUBSAMPLE,
        filter_threshold: float | None = DEFAULT,
        scene: str | Path = "basic",
        progress: bool = True,
        asf: str | Path | None = None,
        resolve_contacts: bool = True,
    ) -> MotionDatabase:
        """Build from mocap files, dispatching on extension (``.amc`` with its ``.asf`` next
        to it or ``asf``, ``.bvh``); a directory stands for every such file below it.

        ``resolve_contacts`` (default): every frame that penetrates itself deeper than 1 cm
        is projected to the nearest penetration-free posture, and frames that would need
        more than 5 cm are dropped (:mod:`topoik_robot.motions.resolve`); the counts and
        displacements are in :attr:`import_stats` (and ``topoik db info``). False keeps
        the raw retargeted frames."""
        from .motions.resolve import ImportResolver
        from .motions.retarget import retarget_file

        files = _expand(paths)
        char = character or Character()
        resolver = ImportResolver(char) if resolve_contacts else None
        poses, rs, rf, names = [], [], [], []
        for path in progress_bar(files, "importing", progress, unit="file"):
            r = retarget_file(path, char, subsample=subsample, asf=asf)
            q, frames = r.poses, r.frames
            if resolver is not None and len(q):
                keep, q = resolver(q)
                q, frames = q[keep], frames[keep]
            if len(q) == 0:
                continue
            poses.append(q)
            rs.append(np.full(len(q), len(names)))
            rf.append(frames)
            names.append(r.source)
        if not poses:
            raise DatabaseError("empty motion database: the files gave no frames")
        db = cls.from_poses(np.concatenate(poses), char, scene=scene, sources=names,
                            record_source=np.concatenate(rs),
                            record_frame=np.concatenate(rf), filter_threshold=filter_threshold)
        if resolver is not None:
            db.import_stats = resolver.stats.as_dict(resolver.max_displacement)
        return db

    @classmethod
    def from_asf_amc(
        cls,
        asf: str | Path | None,
        amc_paths: str | Path | Sequence[str | Path],
        character: Character | None = None,
        *,
        subsample: int = DEFAULT_SUBSAMPLE,
        filter_threshold: float | None = DEFAULT,
        scene: str | Path = "basic",
        progress: bool = True,
        resolve_contacts: bool = True,
    ) -> MotionDatabase:
        """Build from AMC clips of one ASF skeleton (``asf`` None: the ``.asf`` next to each);
        ``resolve_contacts`` as in :meth:`from_mocap`."""
        files = _expand(amc_paths, (".amc",))
        return cls.from_mocap(files, character, subsample=subsample,
                              filter_threshold=filter_threshold, scene=scene,
                              progress=progress, asf=asf, resolve_contacts=resolve_contacts)

    @classmethod
    def from_bvh(
        cls,
        paths: str | Path | Sequence[str | Path],
        character: Character | None = None,
        *,
        subsample: int = DEFAULT_SUBSAMPLE,
        filter_threshold: float | None = DEFAULT,
        scene: str | Path = "basic",
        progress: bool = True,
        resolve_contacts: bool = True,
    ) -> MotionDatabase:
        """Build from cgspeed CMU BVH files (the synthetic first T-pose frame is skipped);
        ``resolve_contacts`` as in :meth:`from_mocap`."""
        files = _expand(paths, (".bvh",))
        return cls.from_mocap(files, character, subsample=subsample,
                              filter_threshold=filter_threshold, scene=scene, progress=progress,
                              resolve_contacts=resolve_contacts)

    @classmethod
    def default(cls, kind: str = "basic", character: Character | None = None) -> MotionDatabase:
        """The default database of a scene kind ("basic", "chair", "ladder"), as shipped.

        Loaded from the package's ``databases/default_<kind>.npz`` (read once per process),
        so every install sees the same records whatever its MuJoCo or numpy version; it is
        never regenerated here. Developers regenerate it with :meth:`generate_default`
        (``topoik db build --source default:KIND``); the file records the digests of the
        generator's inputs (:func:`topoik_robot.motions.library.input_digests`), and the
        tests fail when they no longer match.
        """
        path = default_database_path(kind)
        char = character or Character()
        key = (kind, str(char.path))
        if key not in _MEMO:
            _MEMO[key] = cls.load(path, char)
        return _MEMO[key]

    @classmethod
    def generate_default(cls, kind: str = "basic", character: Character | None = None, *,
                         filter_threshold: float | None = DEFAULT,
                         progress: bool = False) -> MotionDatabase:
        """Regenerate a default database from :mod:`topoik_robot.motions.library`
        (deterministic, about 15 s per kind) and filter it with the per-scene threshold
        :data:`LIBRARY_THRESHOLD` (unless ``filter_threshold`` is given, m^2). The result
        has the shipped database's records up to the floating-point rounding of the
        MuJoCo/numpy build (the authoring IK is iterative, and the 1 cm audit keeps or
        drops borderline frames). ``progress`` prints one line per stage to stderr."""
        if kind not in SCENE_KINDS:
            raise DatabaseError(f"unknown database kind {kind!r}; known: {', '.join(SCENE_KINDS)}")
        from .motions import library

        char = character or Character()
        threshold = LIBRARY_THRESHOLD[kind] if filter_threshold is DEFAULT else filter_threshold
        stats: dict = {}
        poses, sources, record_source, record_frame = library.generate(
            kind, char, stats=stats, progress=progress)
        db = cls.from_poses(poses, char, scene=kind, sources=sources,
                            record_source=record_source, record_frame=record_frame,
                            filter_threshold=threshold)
        db.provenance = library.provenance(kind)
        db.provenance["generated"] = str(stats["generated"])
        db.provenance["dropped"] = str(stats["dropped"])
        if progress:
            print(f"library {kind}: {stats['generated'] - stats['dropped']} postures -> "
                  f"{len(db)} records (near-duplicate threshold {threshold} m^2)",
                  file=sys.stderr, flush=True)
        return db

    # ------------------------------------------------------------------ selection
    def subset(self, indices: Any) -> MotionDatabase:
        """A database of the selected records (indices or a boolean mask)."""
        idx = np.asarray(indices)
        if idx.dtype == bool:
            if idx.shape != (len(self),):
                raise DatabaseError(f"mask must have shape ({len(self)},)")
            idx = np.flatnonzero(idx)
        idx = idx.astype(int).reshape(-1)
        if idx.size == 0:
            raise DatabaseError("empty motion database: subset selects no records")
        if idx.min() < -len(self) or idx.max() >= len(self):
            raise DatabaseError(f"subset index out of range for {len(self)} records")
        return MotionDatabase(
            poses=self.poses[idx], points=self.points[idx], gli=self.gli[idx],
            object_gli=None if self.object_gli is None else self.object_gli[idx],
            sources=self.sources, record_source=self.record_source[idx],
            record_frame=self.record_frame[idx], scene=self.scene, character=self.character,
            curves=self.curves, interaction=self.interaction,
            filter_threshold=self.filter_threshold, normalized=self.normalized,
            provenance=self.provenance, import_stats=self.import_stats)

    def filtered(self, threshold: float = DEFAULT_THRESHOLD) -> MotionDatabase:
        """Near-duplicates removed (keep-first, threshold in m^2; see the module docstring)."""
        db = self.subset(filter_indices(self.points, threshold))
        db.filter_threshold = float(threshold)
        return db

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` atomically (temp file in the same folder, then ``os.replace``).

        Raises :class:`DatabaseError` naming the path when its folder does not exist or is
        not writable (checked before anything is written; :func:`check_writable` lets a
        caller check before long work)."""
        path = check_writable(path)
        ch = self.character
        data: dict[str, np.ndarray] = {
            "magic": np.array(_MAGIC),
            "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
            "scene": np.array(self.scene),
            "normalized": np.array(self.normalized),
            "nq": np.array(ch.nq, dtype=np.int64),
            "joint_names": np.array(ch.joint_names, dtype=str),
            "point_names": np.array(ch.point_names, dtype=str),
            "poses": self.poses,
            "gli": self.gli,
            "sources": np.array(self.sources, dtype=str),
            "record_source": self.record_source.astype(np.int64),
            "record_frame": self.record_frame.astype(np.int64),
            "curve_names": np.array(self.curves.names, dtype=str),
            "curve_points": np.array([p for c in self.curves.names for p in BODY_CURVES[c]],
                                     dtype=str),
            "curve_lengths": np.array([len(BODY_CURVES[c]) for c in self.curves.names],
                                      dtype=np.int64),
            "filter_threshold": np.array(np.nan if self.filter_threshold is None
                                         else self.filter_threshold),
            "provenance_keys": np.array(list(self.provenance), dtype=str),
            "provenance_values": np.array(list(self.provenance.values()), dtype=str),
            "import_stat_keys": np.array(list(self.import_stats), dtype=str),
            "import_stat_values": np.array(list(self.import_stats.values()), dtype=float),
        }
        if self.object_gli is not None and self.interaction is not None:
            data["object_gli"] = self.object_gli
            data["object_vertices"] = np.concatenate(self.interaction.object_vertices)
            data["object_lengths"] = np.array([len(v) for v in self.interaction.object_vertices],
                                              dtype=np.int64)
        try:
            atomic_write(path, lambda fh: np.savez_compressed(fh, **data))
        except OSError as exc:
            raise DatabaseError(f"{path}: cannot write database: {exc.strerror or exc}") from exc
        return path

    @classmethod
    def load(cls, path: str | Path, character: Character | None = None) -> MotionDatabase:
        """Read a file written by :meth:`save`; :class:`DatabaseError` naming the file if it
        is damaged, malformed, or built for another model or format version.

        Files of format version 1 (before ``normalized`` was stored) are read too: their
        records count as normalized exactly when every one has its root at x = y = 0 with
        heading 0 (:func:`is_normalized`), which is how version 1 built scene "basic"."""
        path = Path(path)
        if not path.is_file():
            raise DatabaseError(f"{path}: no such database file")
        try:
            with np.load(path, allow_pickle=False) as z:
                if not hasattr(z, "files"):
                    raise DatabaseError(f"{path}: not a motion database (.npz): a bare array")
                arrays = {k: z[k] for k in z.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error,
                NotImplementedError) as exc:
            raise DatabaseError(f"{path}: not a motion database (.npz) or damaged: "
                                f"{_one_line(exc)}") from exc
        try:
            return cls._from_arrays(path, arrays, character or Character())
        except (TypeError, ValueError, IndexError, KeyError) as exc:
            if isinstance(exc, DatabaseError):
                raise
            raise DatabaseError(f"{path}: malformed database: {_one_line(exc)}") from exc

    @classmethod
    def _from_arrays(cls, path: Path, arrays: dict[str, np.ndarray],
                     char: Character) -> MotionDatabase:
        def get(key: str) -> np.ndarray:
            if key not in arrays:
                raise DatabaseError(f"{path}: malformed database: missing {key!r}")
            return arrays[key]

        if "magic" not in arrays or str(arrays["magic"]) != _MAGIC:
            raise DatabaseError(f"{path}: not a topoik motion database")
        version = int(get("format_version"))
        if version not in READ_VERSIONS:
            raise DatabaseError(f"{path}: database format version {version}, this version of "
                                f"topoik reads versions {', '.join(map(str, READ_VERSIONS))}; "
                                "rebuild it")
        names = [str(s) for s in get("joint_names")]
        nq = int(get("nq"))
        if nq != char.nq or names != list(char.joint_names):
            raise DatabaseError(f"{path}: database was built for another model (nq {nq}, "
                                f"{len(names)} hinges); this model has nq {char.nq}")
        curve_names = tuple(str(s) for s in get("curve_names"))
        pts = [str(s) for s in get("curve_points")]
        lengths = get("curve_lengths").astype(int)
        if (set(curve_names) - set(BODY_CURVES) or int(lengths.sum()) != len(pts)
                or [p for c in curve_names for p in BODY_CURVES[c]] != pts):
            raise DatabaseError(f"{path}: database uses other body curves than this version")
        poses = np.asarray(get("poses"), dtype=float)
        gli = np.asarray(get("gli"), dtype=float)
        n = poses.shape[0] if poses.ndim == 2 else -1
        if poses.ndim != 2 or poses.shape[1] != nq:
            raise DatabaseError(f"{path}: malformed database: poses shape {poses.shape}")
        if n == 0:
            raise DatabaseError(f"{path}: empty motion database")
        if gli.shape != (n, len(curve_names) * (len(curve_names) - 1) // 2):
            raise DatabaseError(f"{path}: malformed database: gli shape {gli.shape}")
        sources = [str(s) for s in get("sources")]
        rs = get("record_source").astype(np.int64)
        rf = get("record_frame").astype(np.int64)
        if rs.shape != (n,) or rf.shape != (n,) or (n and (rs.min() < 0 or
                                                           rs.max() >= len(sources))):
            raise DatabaseError(f"{path}: malformed database: bad record provenance")
        if not (np.all(np.isfinite(poses)) and np.all(np.isfinite(gli))):
            raise DatabaseError(f"{path}: malformed database: non-finite values")
        body = BodyCurves(char, curve_names)
        interaction, ogli = None, None
        if "object_gli" in arrays:
            verts = np.asarray(get("object_vertices"), dtype=float)
            olen = get("object_lengths").astype(int)
            if verts.ndim != 2 or verts.shape[1] != 3 or int(olen.sum()) != verts.shape[0]:
                raise DatabaseError(f"{path}: malformed database: bad object curves")
            interaction = InteractionCurves(
                body=body, object_vertices=tuple(np.split(verts, np.cumsum(olen)[:-1])))
            ogli = np.asarray(get("object_gli"), dtype=float)
            if ogli.shape != (n, interaction.n_values):
                raise DatabaseError(f"{path}: malformed database: object_gli shape {ogli.shape}")
        scene = str(get("scene"))
        thr = float(arrays.get("filter_threshold", np.nan))
        data_normalized = is_normalized(char, poses)
        if version >= 2:
            normalized = bool(get("normalized"))
            if normalized and not data_normalized:
                raise DatabaseError(f"{path}: malformed database: marked normalized, but "
                                    "records have a root translation or heading")
        else:
            normalized = data_normalized
        provenance = _pairs(path, arrays, "provenance", str)
        import_stats = _pairs(path, arrays, "import_stat", float)
        points = char.points_batch(poses)
        # The stored GLI must be this model's: a model with the same joints but other bone
        # lengths would silently give other postures.
        k = min(n, 16)
        if not np.allclose(body.gli_vector(points[:k]), gli[:k], atol=1e-6):
            raise DatabaseError(f"{path}: database was built for another model geometry "
                                "(stored GLI does not match this model's)")
        return cls(poses=poses, points=points, gli=gli, object_gli=ogli, sources=sources,
                   record_source=rs, record_frame=rf, scene=scene, character=char,
                   curves=body, interaction=interaction,
                   filter_threshold=None if np.isnan(thr) else thr, normalized=normalized,
                   provenance=provenance, import_stats=import_stats)


def _pairs(path: Path, arrays: dict[str, np.ndarray], stem: str, kind: type) -> dict:
    """A saved dict: arrays ``<stem>_keys`` and ``<stem>_values`` (absent in version 1)."""
    keys, values = arrays.get(f"{stem}_keys"), arrays.get(f"{stem}_values")
    if keys is None and values is None:
        return {}
    if keys is None or values is None or keys.shape != values.shape or keys.ndim != 1:
        raise DatabaseError(f"{path}: malformed database: bad {stem} entries")
    return {str(k): kind(v) for k, v in zip(keys, values, strict=True)}


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def check_writable(path: str | Path) -> Path:
    """``path`` as a Path if a file can be written there (its folder exists and is writable,
    and it is not a folder); else :class:`DatabaseError` naming it. Call before long work so
    a bad output path fails at once, with nothing written."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise DatabaseError(f"{path}: is a folder, not a database file path")
    if not folder.is_dir():
        raise DatabaseError(f"{path}: cannot write database: no such folder {folder}")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise DatabaseError(f"{path}: cannot write database: permission denied")
    return path


_MEMO: dict[tuple[str, str], MotionDatabase] = {}


def default_database_path(kind: str) -> Path:
    """The shipped file of the default database of ``kind`` (package data, ``databases/``)."""
    if kind not in SCENE_KINDS:
        raise DatabaseError(f"unknown database kind {kind!r}; known: {', '.join(SCENE_KINDS)}")
    from ._resources import data_path

    try:
        return data_path("databases", f"default_{kind}.npz")
    except ModelError as exc:
        raise DatabaseError(f"default database {kind!r} is not installed: {exc}") from exc


def _expand(paths: str | Path | Sequence[str | Path],
            exts: tuple[str, ...] = (".amc", ".bvh")) -> list[Path]:
    """Files from paths; a directory stands for its motion files (sorted, recursive)."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    out: list[Path] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            found = sorted(f for f in p.rglob("*") if f.suffix.lower() in exts)
            if not found:
                raise DatabaseError(f"{p}: no {'/'.join(exts)} files found")
            out.extend(found)
        elif p.is_file():
            if p.suffix.lower() not in exts:
                raise MotionFileError(p, None, f"expected a {'/'.join(exts)} file")
            out.append(p)
        else:
            raise MotionFileError(p, None, "no such file")
    if not out:
        raise DatabaseError("no motion files given")
    return out
