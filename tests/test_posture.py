import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from topoik_robot.posture import pose_to_vector, vector_to_pose
from topoik_robot.rotations import quat_to_rotvec, right_jacobian, rotvec_to_quat

vec3 = st.tuples(*[st.floats(-1.7, 1.7)] * 3).map(np.array)  # |r| < pi: unique


@given(vec3)
def test_rotvec_quat_round_trip(r):
    q = rotvec_to_quat(r)
    assert abs(np.linalg.norm(q) - 1) < 1e-12
    np.testing.assert_allclose(quat_to_rotvec(q), r, atol=1e-9)
    np.testing.assert_allclose(quat_to_rotvec(-q), r, atol=1e-9)  # double cover


@settings(max_examples=50)
@given(vec3, vec3)
def test_right_jacobian_maps_rotvec_rate_to_body_velocity(r, d):
    eps = 1e-6
    d = d / (np.linalg.norm(d) + 1e-9)

    def mat(v):
        w, x, y, z = rotvec_to_quat(v)
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

    rel = mat(r).T @ (mat(r + eps * d) - mat(r - eps * d)) / (2 * eps)  # skew(body omega)
    omega = np.array([rel[2, 1], rel[0, 2], rel[1, 0]])
    np.testing.assert_allclose(omega, right_jacobian(r) @ d, atol=1e-5)


def test_pose_vector_round_trip(character):
    pose = character.standing_pose()
    x = pose_to_vector(pose)
    assert x.shape == (character.nv,)
    np.testing.assert_allclose(vector_to_pose(x), pose, atol=1e-12)
    batch = np.stack([pose, pose])
    assert pose_to_vector(batch).shape == (2, character.nv)
