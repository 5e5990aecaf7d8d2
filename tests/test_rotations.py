import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from topoik_robot import rotations as R


def _quat_matrix(q):
    w, x, y, z = q
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def test_euler_quat_is_the_euler_matrix():
    """qz(yaw) qy(pitch) qx(roll) in degrees is Rz Ry Rx: the fixed-axis XYZ matrix."""
    rng = np.random.default_rng(0)
    for yaw, pitch, roll in rng.uniform(-170, 170, (10, 3)):
        m = R.euler_matrix(np.deg2rad([roll, pitch, yaw]), "XYZ")
        np.testing.assert_allclose(_quat_matrix(R.euler_quat(yaw, pitch, roll)), m, atol=1e-12)


def test_axis_rotations_agree():
    a = 0.7
    for axis, f in (("X", R.rot_x), ("Y", R.rot_y), ("Z", R.rot_z)):
        vec = np.eye(3)["XYZ".index(axis)]
        np.testing.assert_allclose(f(a), R.axis_angle_matrix(vec, np.array([a]))[0], atol=1e-12)
        np.testing.assert_allclose(f(a), R.axis_rotation(axis, a), atol=0)


def test_matrix_to_quat_round_trip_with_w_positive():
    rots = Rotation.random(20, random_state=1).as_matrix()
    q = R.matrix_to_quat(rots)
    assert (q[:, 0] >= 0).all()
    np.testing.assert_allclose(np.array([_quat_matrix(x) for x in q]), rots, atol=1e-12)


@pytest.mark.parametrize("batch", [False, True])
def test_turn_by_minus_heading_faces_forward(batch):
    q = R.euler_quat(63.0, 10.0, -5.0)
    assert R.heading(q) == pytest.approx(np.deg2rad(63.0))
    qq = np.stack([q, q]) if batch else q
    turned = R.turn(qq, -R.heading(qq))
    np.testing.assert_allclose(R.heading(turned), 0.0, atol=1e-12)


def test_cmu_to_mujoco_is_a_proper_rotation():
    np.testing.assert_allclose(R.CMU_TO_MUJOCO @ R.CMU_TO_MUJOCO.T, np.eye(3))
    assert np.linalg.det(R.CMU_TO_MUJOCO) == pytest.approx(1.0)
    np.testing.assert_array_equal(R.CMU_TO_MUJOCO @ [1.0, 2.0, 3.0], [3.0, 1.0, 2.0])
