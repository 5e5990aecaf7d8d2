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


def test_wrap_degrees():
    np.testing.assert_allclose(R.wrap_degrees([180, -180, 190, -190, 540, 0.5]),
                               [180, 180, -170, 170, 180, 0.5])


def test_axis_angle_product_is_the_product_of_the_hinges():
    rng = np.random.default_rng(2)
    axes = Rotation.random(3, random_state=3).as_matrix()[:, 0]  # three unit axes
    ang = rng.uniform(-3, 3, (5, 3))
    want = [R.axis_angle_matrix(axes[0], a[:1]) @ R.axis_angle_matrix(axes[1], a[1:2])
            @ R.axis_angle_matrix(axes[2], a[2:]) for a in ang]
    np.testing.assert_allclose(R.axis_angle_product(axes, ang), np.concatenate(want), atol=1e-12)
    np.testing.assert_array_equal(R.axis_angle_product(axes[:0], ang[:, :0]),
                                  np.broadcast_to(np.eye(3), (5, 3, 3)))


def test_nearest_axis_angle_recovers_a_rotation_about_the_axis():
    """Exact for a rotation about the axis; for a perturbed one, no nearby angle is nearer."""
    axis = np.array([0.6, 0.0, 0.8])
    theta = np.array([-2.5, -0.3, 0.0, 1.2, 3.0])
    rot = R.axis_angle_matrix(axis, theta)
    np.testing.assert_allclose(R.nearest_axis_angle(rot, axis), theta, atol=1e-12)
    noisy = rot @ Rotation.from_rotvec([0.05, -0.08, 0.02]).as_matrix()
    best = R.nearest_axis_angle(noisy, axis)
    err = lambda a: np.linalg.norm(R.axis_angle_matrix(axis, a) - noisy, axis=(1, 2))  # noqa: E731
    for d in (-1e-3, 1e-3):
        assert np.all(err(best) <= err(best + d))


def test_skew_basis_gives_cross_products():
    from topoik_robot.rotations import SKEW_BASIS

    rng = np.random.default_rng(3)
    a, p = rng.normal(size=3), rng.normal(size=3)
    k = (SKEW_BASIS @ a).reshape(3, 3)  # k[e, c]
    np.testing.assert_allclose(p @ k, np.cross(a, p), atol=1e-15)
