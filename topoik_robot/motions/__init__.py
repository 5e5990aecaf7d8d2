"""Posture sources: CMU ASF/AMC and BVH import, retargeted onto the humanoid.

``retarget_file(path)`` turns a ``.amc`` (with its ``.asf``) or a cgspeed ``.bvh`` into
humanoid poses (T, nq); the parsers (``read_asf``, ``read_amc``, ``read_bvh``) raise
:class:`~topoik_robot.errors.MotionFileError` naming the file and line on any defect.
"""

from ..rotations import wrap_degrees
from .amc import AmcMotion, read_amc
from .asf import AsfBone, AsfSkeleton, asf_forward_kinematics, read_asf
from .bvh import BvhJoint, BvhMotion, read_bvh
from .conventions import BVH_TO_ASF, CMU_UNIT
from .retarget import Retargeted, retarget_amc, retarget_bvh, retarget_file

__all__ = [
    "AmcMotion", "AsfBone", "AsfSkeleton", "BVH_TO_ASF", "BvhJoint", "BvhMotion", "CMU_UNIT",
    "Retargeted", "asf_forward_kinematics", "read_amc", "read_asf", "read_bvh",
    "retarget_amc", "retarget_bvh", "retarget_file", "wrap_degrees",
]
