"""Generate models/humanoid.xml: a standard-size human on the CMU ASF skeleton.

Run from the repository root:  python tools/build_humanoid.py PATH/TO/cmu/asfamc

Skeleton: the CMU Acclaim bone tree. Bone directions and lengths are the mean of the CMU
subjects' ASF files, scaled uniformly to a 1.75 m stature (Armstrong 1988 style
50th-percentile male, as in the paper). Hinge axes are the ASF ``axis`` frames (identical
for every CMU subject), so AMC Euler angles copy onto the hinges one for one.

Frames: MuJoCo is Z-up; the humanoid faces +x with +y its left. CMU is Y-up, facing +z with
+x its left, so a CMU vector (x, y, z) becomes (z, x, y) here (a proper rotation).

The generated file is committed; tests check it stays consistent with this script's
tables (radii bounds, names, ranges).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from topoik_robot.motions.asf import read_asf
from topoik_robot.rotations import CMU_TO_MUJOCO

STATURE = 1.75  # m
U = CMU_TO_MUJOCO  # CMU (Y-up) -> MuJoCo (Z-up)

BONES = [  # (name, parent) in ASF hierarchy order; fingers and thumbs merged into the hand
    ("lhipjoint", "root"), ("lfemur", "lhipjoint"), ("ltibia", "lfemur"), ("lfoot", "ltibia"),
    ("ltoes", "lfoot"),
    ("rhipjoint", "root"), ("rfemur", "rhipjoint"), ("rtibia", "rfemur"), ("rfoot", "rtibia"),
    ("rtoes", "rfoot"),
    ("lowerback", "root"), ("upperback", "lowerback"), ("thorax", "upperback"),
    ("lowerneck", "thorax"), ("upperneck", "lowerneck"), ("head", "upperneck"),
    ("lclavicle", "thorax"), ("lhumerus", "lclavicle"), ("lradius", "lhumerus"),
    ("lwrist", "lradius"), ("lhand", "lwrist"),
    ("rclavicle", "thorax"), ("rhumerus", "rclavicle"), ("rradius", "rhumerus"),
    ("rwrist", "rradius"), ("rhand", "rwrist"),
]

# Hinge ranges, degrees, per ASF dof (rx, ry, rz order as in the ASF). The union of the ASF
# limits and the 0.5-99.5 percentile of all CMU clips in shared/data/cmu/asfamc (Euler
# triples canonicalized to the representation nearest the rest pose), widened by 10 degrees;
# knee and elbow flexion capped at the ASF's 170.
RANGES = {
    "lfemur": [(-170, 35), (-80, 80), (-70, 80)], "ltibia": [(-10, 170)],
    "lfoot": [(-60, 100), (-80, 50)], "ltoes": [(-100, 65)],
    "rfemur": [(-170, 30), (-80, 80), (-80, 70)], "rtibia": [(-10, 170)],
    "rfoot": [(-65, 100), (-60, 80)], "rtoes": [(-100, 70)],
    "lowerback": [(-30, 60), (-40, 40), (-40, 40)], "upperback": [(-30, 55), (-40, 40), (-40, 40)],
    "thorax": [(-30, 55), (-40, 40), (-40, 40)], "lowerneck": [(-35, 55), (-40, 40), (-45, 40)],
    "upperneck": [(-35, 55), (-40, 40), (-40, 60)], "head": [(-30, 55), (-40, 40), (-40, 45)],
    "lclavicle": [(-30, 20), (-15, 30)], "lhumerus": [(-105, 110), (-100, 100), (-100, 130)],
    "lradius": [(-10, 170)], "lwrist": [(-180, 95)], "lhand": [(-80, 80), (-45, 45)],
    "rclavicle": [(-20, 30), (-30, 15)], "rhumerus": [(-100, 115), (-150, 100), (-130, 100)],
    "rradius": [(-10, 170)], "rwrist": [(-180, 115)], "rhand": [(-80, 80), (-45, 45)],
}
# The hands are the exception: the data's percentiles reach 112 degrees of side bend
# (hand_rz, marker error at the fingers), which looked unnatural in the chair scenes, so
# they keep the ASF's +-45 degrees of side bend and about +-80 of flexion and extension.

# Real segment radii (m) = circumference / 2 pi, ANSUR II male means (Gordon et al. 2014,
# "2012 Anthropometric Survey of U.S. Army Personnel"; close to Armstrong 1988's
# 50th-percentile aviator): biceps circumference (flexed) 358 mm, forearm (flexed) 299 mm,
# wrist 175 mm, thigh 626 mm, lower thigh (above knee) 402 mm, calf 391 mm, ankle 224 mm,
# neck 399 mm. Capsule radii below are 70-100 % of these (the ratio is written into the
# model next to each geom).
REAL_RADIUS = {
    "upper_arm": 0.358 / (2 * np.pi), "forearm": 0.299 / (2 * np.pi),
    "wrist": 0.175 / (2 * np.pi), "thigh": 0.626 / (2 * np.pi),
    "lower_thigh": 0.402 / (2 * np.pi), "calf": 0.391 / (2 * np.pi),
    "ankle": 0.224 / (2 * np.pi), "neck": 0.399 / (2 * np.pi),
}
CAPSULE = {  # segment -> (radius m, real-radius key); near the 70 % floor where limbs meet
    "thigh": (0.0705, "thigh"), "knee": (0.0455, "lower_thigh"), "shank": (0.0442, "calf"),
    "upper_arm": (0.0405, "upper_arm"), "forearm": (0.0337, "forearm"),
    "distal_forearm": (0.022, "wrist"), "neck": (0.046, "neck"),
}
# Where capsules lie along their bone: (start, end) as fractions of the bone vector.
# The thigh capsule starts 2 cm below the hip joint centre (5 % of the 0.42 m femur), so
# its 70 mm end cap reaches 5 cm above the joint: ANSUR's thigh circumference is taken at
# the gluteal furrow, below the joint; the hip above it is the pelvis geom's (a cap
# starting at the joint centre stuck 7 cm up into the iliac region, where resting hands
# met it).
CAPSULE_SPAN = {
    "thigh": (0.05, 0.55), "knee": (0.55, 0.92), "shank": (0.08, 0.86), "neck": (0.0, 1.0),
    "upper_arm": (0.1, 0.9), "forearm": (0.05, 1.0), "distal_forearm": (0.0, 0.8),
}
# Torso: ellipsoids (semi-axes below: depth x, breadth y, height z) overlapping along the
# spine; an ellipse has no corners for a forearm crossing the chest to catch on. Breadths
# about 85 % of ANSUR chest breadth 332 / waist breadth 322 mm at their widest, depths
# about 90 % of chest depth 256 / waist depth 248 mm; the lower chest (rib cage below the
# nipples, narrower and shallower than the chest at the nipples where ANSUR measures) is
# 272 x 220 mm, 82 % / 86 % of chest breadth / depth. Pelvis: an ellipsoid 270 wide,
# 200 deep, 150 high (inside the former 240 x 200 x 150 box's depth and height): hip
# breadth 360 mm is at the greater trochanters, which the thigh capsules cover; the
# bi-iliac breadth with its soft tissue is about 280-300 mm (93 % of 290). The body's
# cross-section at the hips is rounded at the front (anterior iliac spines, groin), not a
# box corner: a box put a hand resting at the front of the hip 2-4 cm inside the pelvis.
# Hand: breadth 89, thickness ~30, length 193 mm open, palm (wrist crease to knuckles)
# ~110 mm; the palm box spans 100 mm from the wrist (palm and the proximal finger
# phalanges: a relaxed or closed hand curls its fingers), 80 mm broad (90 %), 22 mm
# thick (73 %). Foot length 270, breadth 102 mm (forefoot box 72 mm, toes 66 mm). Head
# circumference 574 mm (r 91 mm).
BOX = {  # name -> (fraction along bone, offset (3,), half sizes / semi-axes (3,))
    "pelvis": (0.0, (0.01, 0.0, -0.045), (0.1, 0.135, 0.075)),  # ellipsoid semi-axes
    "abdomen": (0.55, (0.0, 0.0, 0.0), (0.106, 0.1375, 0.091)),
    "lower_chest": (0.5, (0.005, 0.0, 0.0), (0.11, 0.136, 0.084)),
    "upper_chest": (0.45, (0.0, 0.0, 0.0), (0.109, 0.141, 0.098)),
    "toes": (0.45, (0.0, 0.0, 0.012), (0.035, 0.033, 0.011)),
}
#: Real half depth / half breadth (m) each torso ellipsoid is compared with (ANSUR II).
TORSO_REAL = {"pelvis": (None, 0.145), "abdomen": (0.124, 0.161),
              "lower_chest": (0.128, 0.166), "upper_chest": (0.128, 0.166)}
TORSO_SHAPE = "ellipsoid"  # "box" or "ellipsoid" (semi-axes = the BOX half sizes)
PALM = (0.055, (0.04, 0.05, 0.011))  # centre along the hand direction (m), half sizes
FOOT = (0.036, 0.024)  # half breadth, half height of the forefoot box (to the ball)
# The rear foot is narrower than the ball: heel breadth about 69 mm (ANSUR male mean),
# box 50 mm (72 %); it runs from the heel to HEEL_SPAN of the way to the ball.
HEEL = (0.025, 0.024)
HEEL_SPAN = 0.4
HEAD_RADIUS = 0.085


def _torso_ratios(name: str) -> str:
    """Model comment: a torso ellipsoid's semi-axes as percentages of the real ones."""
    half = BOX[name][2]
    parts = [f"{label} {half[k] * 1000:.0f} mm = {100 * half[k] / real:.0f}% of real "
             f"{real * 1000:.0f} mm" for k, label, real in
             ((0, "half depth", TORSO_REAL[name][0]), (1, "half breadth", TORSO_REAL[name][1]))
             if real is not None]
    return "; ".join(parts)


def mean_skeleton(asf_dir: Path) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Mean bone vectors (CMU frame, metres) and hinge axis frames C over all subjects."""
    skeletons = [read_asf(p) for p in sorted(asf_dir.glob("*/*.asf"))]
    if not skeletons:
        raise SystemExit(f"no ASF files under {asf_dir}")
    vectors, axes = {}, {}
    for name, _ in BONES:
        v = np.mean([s.bones[name].direction * s.bones[name].length * s.length_unit
                     for s in skeletons], axis=0)
        vectors[name] = v
        axes[name] = skeletons[0].axis_matrix(name)
    return vectors, axes


def fmt(v) -> str:
    return " ".join(f"{x:.4f}".rstrip("0").rstrip(".") if abs(x) > 5e-5 else "0" for x in v)


def build(asf_dir: Path) -> str:
    vec_cmu, axes_cmu = mean_skeleton(asf_dir)
    vec = {n: U @ v for n, v in vec_cmu.items()}
    children = {n: [c for c, p in BONES if p == n] for n in ["root"] + [b for b, _ in BONES]}

    # Rest pose, legs vertical (CMU rest has them splayed 20 deg: femur axis rz -20): the
    # stature is measured from the sole to the top of the head sphere.
    def leg_height(side: str) -> float:
        return -(vec[f"{side}hipjoint"][2]) + np.linalg.norm(vec[f"{side}femur"]) + np.linalg.norm(
            vec[f"{side}tibia"])

    spine = sum(vec[n][2] for n in ["lowerback", "upperback", "thorax", "lowerneck", "upperneck"])
    head_center = 0.8 * vec["head"][2]
    ankle_height = 0.075
    raw_stature = ankle_height + 0.5 * (leg_height("l") + leg_height("r")) + spine + head_center \
        + HEAD_RADIUS
    scale = (STATURE - ankle_height - HEAD_RADIUS) / (raw_stature - ankle_height - HEAD_RADIUS)
    vec = {n: v * scale for n, v in vec.items()}

    def hinge_axes(name: str) -> dict[str, np.ndarray]:
        c = U @ axes_cmu[name]
        return {"rx": c[:, 0], "ry": c[:, 1], "rz": c[:, 2]}

    out: list[str] = []
    add = out.append

    def cap(body: str, a: float, b: float, r: float, key: str, cls: str = "body",
            offset=None, name: str | None = None) -> None:
        offset = np.zeros(3) if offset is None else offset
        p0, p1 = a * vec[body] + offset, b * vec[body] + offset
        real = REAL_RADIUS[key]
        add(f'<geom name="{body}_{name or key}" class="{cls}" type="capsule" size="{r:.4g}" '
            f'fromto="{fmt(p0)} {fmt(p1)}"/> <!-- r {r * 1000:.0f} mm = '
            f'{100 * r / real:.0f}% of real {real * 1000:.0f} mm -->')

    def box(body: str, name: str, pos, half, axis_along=None) -> None:
        if axis_along is None:
            add(f'<geom name="{body}_{name}" type="box" pos="{fmt(pos)}" size="{fmt(half)}"/>')
            return
        # A box from a to b, breadth half[0] across (horizontal), height half[1]. Not
        # MuJoCo's fromto: for a box that takes size[0] for both cross-section half sizes.
        a, b = (np.asarray(p, dtype=float) for p in axis_along)
        x = (b - a) / np.linalg.norm(b - a)
        y = np.cross([0.0, 0.0, 1.0], x)
        y /= np.linalg.norm(y)
        length = 0.5 * np.linalg.norm(b - a)
        add(f'<geom name="{body}_{name}" type="box" pos="{fmt(0.5 * (a + b))}" '
            f'xyaxes="{fmt(x)} {fmt(y)}" size="{fmt([length, half[0], half[1]])}"/>')

    def seg(body: str, segment: str, name: str, offset=None) -> None:
        """Capsule ``segment`` of CAPSULE/CAPSULE_SPAN on ``body``, geom ``<body>_<name>``."""
        r, key = CAPSULE[segment]
        a, b = CAPSULE_SPAN[segment]
        cap(body, a, b, r, key, offset=offset, name=name)

    def torso_box(body: str, name: str, v: np.ndarray) -> None:
        frac, off, half = BOX[name]
        if TORSO_SHAPE == "ellipsoid":
            add(f'<geom name="{body}_{name}" type="ellipsoid" pos="{fmt(frac * v + np.array(off))}" '
                f'size="{fmt(half)}"/> <!-- {_torso_ratios(name)} -->')
        else:
            box(body, name, frac * v + np.array(off), np.array(half))

    def geoms(body: str) -> None:
        v = vec[body]
        side = body[0]
        if body.endswith("femur"):
            seg(body, "thigh", "thigh")
            seg(body, "knee", "lower_thigh")
        elif body.endswith("tibia"):
            seg(body, "shank", "calf")
        elif body.endswith("foot"):
            # flat at rest: from 6 cm behind the ankle (heel) to the ball of the foot
            sole = -ankle_height + 0.012
            heel = np.array([-0.055, 0.0, sole + 0.03])
            ball = np.array([v[0], v[1], sole + 0.022])
            # Two boxes: the heel and the narrower rear foot, then the forefoot up to the ball.
            mid = heel + HEEL_SPAN * (ball - heel)
            box(body, "heel", None, np.array(HEEL), axis_along=(heel, mid))
            box(body, "foot", None, np.array(FOOT), axis_along=(mid, ball))
        elif body.endswith("toes"):
            sole = -ankle_height + 0.012 - vec[f"{side}foot"][2]
            frac, off, half = BOX["toes"]
            add(f'<geom name="{body}_toes" type="box" pos="{fmt(frac * v + off + [0, 0, sole])}" '
                f'size="{fmt(half)}"/>')
        elif body == "lowerback":
            torso_box(body, "abdomen", v)
        elif body == "upperback":
            torso_box(body, "lower_chest", v)
        elif body == "thorax":
            torso_box(body, "upper_chest", v)
        elif body in ("lowerneck", "upperneck"):
            seg(body, "neck", "neck")
        elif body == "head":
            add(f'<geom name="head_skull" type="sphere" size="{HEAD_RADIUS}" '
                f'pos="{fmt(0.8 * v + [0.015, 0, 0])}"/> <!-- head circumference 574 mm: r 91 mm -->')
        elif body.endswith("humerus"):
            seg(body, "upper_arm", "upper_arm")
        elif body.endswith("radius"):
            seg(body, "forearm", "forearm")
        elif body.endswith("wrist"):
            seg(body, "distal_forearm", "wrist")
        elif body.endswith("hand"):
            d = v / np.linalg.norm(v)
            # palm down at rest: breadth along x (forward), thickness along z
            add(f'<geom name="{body}_palm" type="box" pos="{fmt(PALM[0] * d)}" '
                f'size="{fmt(PALM[1])}"/> <!-- palm + proximal fingers 100 mm; hand breadth 89 mm -->')

    def emit(body: str, depth: int) -> None:
        ind = "  " * depth
        pos = parent_end(body)
        out.append(f"{ind}<body name=\"{body}\" pos=\"{fmt(pos)}\">")
        bone = read_dofs[body]
        # Hinges declared z, y, x: MuJoCo composes hinges in declaration order, so the body
        # rotation is Rz @ Ry @ Rx, the Acclaim fixed-axis XYZ convention of the AMC values.
        axes = hinge_axes(body)
        for dof in ("rz", "ry", "rx"):
            if dof in bone:
                k = bone.index(dof)
                lo, hi = RANGES[body][k]
                out.append(f'{ind}  <joint name="{body}_{dof}" axis="{fmt(axes[dof])}" '
                           f'range="{lo} {hi}"/>')
        start = len(out)
        geoms(body)
        if len(out) == start:  # no collision geometry (hip offsets): give it a token mass
            out.append('<inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>')
        for i in range(start, len(out)):
            out[i] = f"{ind}  {out[i]}"
        if body in SITES:
            for sname, frac, extra in SITES[body]:
                out.append(f'{ind}  <site name="{sname}" pos="{fmt(frac * vec[body] + extra)}"/>')
        for c in children[body]:
            emit(c, depth + 1)
        out.append(f"{ind}</body>")

    def parent_end(body: str) -> np.ndarray:
        p = BONES_PARENT[body]
        return np.zeros(3) if p == "root" else vec[p]

    BONES_PARENT = dict(BONES)
    read_dofs = {}
    ref = read_asf(sorted(asf_dir.glob("*/*.asf"))[0])
    for n, _ in BONES:
        read_dofs[n] = list(ref.bones[n].dofs)
    head_c = 0.8 * vec["head"] + np.array([0.015, 0, 0])
    SITES = {
        "head": [("head", 0.0, head_c)],
        "lhand": [("lhand", 0.0, vec["lhand"] / np.linalg.norm(vec["lhand"]) * 0.09)],
        "rhand": [("rhand", 0.0, vec["rhand"] / np.linalg.norm(vec["rhand"]) * 0.09)],
        "lfoot": [("lfoot", 1.0, np.zeros(3))],
        "rfoot": [("rfoot", 1.0, np.zeros(3))],
        "ltoes": [("ltoes_tip", 1.0, np.zeros(3))],
        "rtoes": [("rtoes_tip", 1.0, np.zeros(3))],
    }
    # Root height at rest (legs splayed as in the CMU rest pose) so the soles touch the floor.
    root_z = ankle_height - 0.5 * sum(
        vec[f"{s}hipjoint"][2] + (vec[f"{s}femur"][2] + vec[f"{s}tibia"][2]) for s in "lr"
    )

    lines = [
        "<!-- GENERATED by tools/build_humanoid.py: edit the script, not this file. -->",
        "<!--",
        f"  Standard-size humanoid (stature {STATURE} m) on the CMU Acclaim skeleton; bone vectors",
        f"  are the mean of the CMU subjects' ASF files scaled by {scale:.4f}. Z up, facing +x.",
        "  Hinges <bone>_rx|ry|rz have the ASF axis frames as axes and are declared z, y, x so",
        "  the body rotation is Rz Ry Rx (AMC fixed-axis XYZ). Ranges in degrees.",
        "  Collision: capsules with radius 70-100 % of the real segment radius (circumference /",
        "  2 pi, ANSUR II male means, Gordon et al. 2014); ellipsoids for the torso and pelvis,",
        "  boxes for hands and feet (sizes from ANSUR, see the script); a sphere for the head.",
        "  Only anatomically adjacent parts are exempt from contact (parent-child pairs by",
        "  MuJoCo's filterparent, the rest in <contact><exclude>).",
        "-->",
        '<mujoco model="topoik_humanoid">',
        '  <compiler angle="degree" autolimits="true"/>',
        '  <option timestep="0.002"/>',
        "  <default>",
        '    <joint type="hinge" limited="true" damping="1" armature="0.01"/>',
        '    <geom contype="1" conaffinity="1" condim="3" margin="0" rgba="0.55 0.6 0.8 1" '
        'density="1000"/>',
        '    <site size="0.015" rgba="1 0.5 0 0.6" group="3"/>',
        '    <default class="body"/>',
        "  </default>",
        "  <worldbody>",
        f'    <body name="root" pos="0 0 {root_z:.4f}">',
        '      <freejoint name="root"/>',
        f'      <geom name="root_pelvis" type="ellipsoid" pos="{fmt(BOX["pelvis"][1])}" '
        f'size="{fmt(BOX["pelvis"][2])}"/> <!-- {_torso_ratios("pelvis")} -->',
    ]
    for c in children["root"]:
        start = len(out)
        emit(c, 3)
        lines.extend(out[start:])
    lines += ["    </body>", "  </worldbody>", "  <contact>"]
    for a, b in EXCLUDES:
        lines.append(f'    <exclude body1="{a}" body2="{b}"/>')
    lines += ["  </contact>", "</mujoco>", ""]
    xml = "\n".join(lines)
    # The rest pose's legs are splayed, so the foot boxes tilt: lift the root until the
    # lowest collision point at rest is exactly on the floor (no floor penetration at rest).
    import mujoco

    from topoik_robot.character import _geom_lowest

    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    low = min(_geom_lowest(model, data, g) for g in range(model.ngeom))
    old = f'<body name="root" pos="0 0 {root_z:.4f}">'
    return xml.replace(old, f'<body name="root" pos="0 0 {root_z - low:.4f}">', 1)


def _excludes() -> list[tuple[str, str]]:
    """Anatomically adjacent pairs that are not parent-child in the body tree."""
    pairs = [("lowerback", "upperback"), ("root", "upperback"), ("lowerback", "thorax"),
             ("upperback", "lowerneck"), ("thorax", "upperneck"), ("lowerneck", "head"),
             ("lclavicle", "rclavicle")]
    for s in "lr":
        pairs += [
            ("root", f"{s}femur"), ("lowerback", f"{s}femur"), (f"{s}hipjoint", f"{s}femur"),
            ("root", f"{s}hipjoint"),
            (f"{s}clavicle", "lowerneck"), (f"{s}clavicle", "upperneck"),
            (f"{s}clavicle", "upperback"),
            (f"{s}humerus", "thorax"), (f"{s}humerus", "lowerneck"),
            (f"{s}radius", f"{s}hand"), (f"{s}humerus", f"{s}wrist"),
            (f"{s}tibia", f"{s}toes"),
        ]
    return pairs


EXCLUDES = _excludes()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    xml = build(Path(sys.argv[1]))
    target = Path(__file__).resolve().parent.parent / "models" / "humanoid.xml"
    target.write_text(xml)
    print(f"wrote {target}")
