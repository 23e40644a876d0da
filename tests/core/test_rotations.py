import numpy as np
import pytest

from threeline.core.geometry import rotations as r


def test_elementary_rotations_match_spec():
    a = 0.3
    c, s = np.cos(a), np.sin(a)
    np.testing.assert_allclose(r.rx(a), [[1, 0, 0], [0, c, -s], [0, s, c]])
    np.testing.assert_allclose(r.ry(a), [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(r.rz(a), [[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_heading_90_maps_body_x_to_east():
    R = r.rph_to_matrix(0.0, 0.0, np.pi / 2)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)   # NED: east
    np.testing.assert_allclose(R @ [0, 1, 0], [-1, 0, 0], atol=1e-15)  # right wing points south


def test_positive_pitch_raises_nose_and_positive_roll_lowers_right_wing():
    R = r.rph_to_matrix(0.0, np.radians(10), 0.0)
    nose = R @ [1, 0, 0]
    assert nose[2] < 0 and nose[0] > 0          # down component negative: nose up
    R = r.rph_to_matrix(np.radians(10), 0.0, 0.0)
    assert (R @ [0, 1, 0])[2] > 0               # right wing goes down


def test_camera_mounting_nominal():
    R = r.boresight_matrix(0, 0, 0)
    # camera z up is body -z (up), camera y left is body -y
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 0, -1])
    np.testing.assert_allclose(R @ [0, 1, 0], [0, -1, 0])
    np.testing.assert_allclose(R @ [1, 0, 0], [1, 0, 0])


def test_round_trips_vectorized():
    rng = np.random.default_rng(1)
    a = rng.uniform(-1.4, 1.4, (500, 3))
    a[:, 2] = rng.uniform(-3.1, 3.1, 500)
    R = r.rph_to_matrix(a[:, 0], a[:, 1], a[:, 2])
    np.testing.assert_allclose(np.stack(r.matrix_to_rph(R), -1), a, atol=1e-12)
    R = r.opk_to_matrix(a[:, 0], a[:, 1], a[:, 2])
    np.testing.assert_allclose(np.stack(r.matrix_to_opk(R), -1), a, atol=1e-12)
    np.testing.assert_allclose(np.stack(r.matrix_to_boresight(r.boresight_matrix(*a.T)), -1), a, atol=1e-12)
    q = r.matrix_to_quaternion(R)
    np.testing.assert_allclose(r.quaternion_to_matrix(q), R, atol=1e-12)


def test_quaternion_edge_cases_and_slerp():
    for R in (np.eye(3), r.rx(np.pi), r.ry(np.pi), r.rz(np.pi), r.rx(np.pi - 1e-9)):
        np.testing.assert_allclose(r.quaternion_to_matrix(r.matrix_to_quaternion(R)), R, atol=1e-9)
    q0 = r.matrix_to_quaternion(r.rz(0.1))
    q1 = r.matrix_to_quaternion(r.rz(0.5))
    np.testing.assert_allclose(r.quaternion_to_matrix(r.slerp(q0, q1, np.array(0.25))), r.rz(0.2), atol=1e-14)
    v = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(r.quaternion_to_rotation_vector(r.rotation_vector_to_quaternion(v)), v, atol=1e-15)


@pytest.mark.parametrize("angle", [1e-3, 0.5])
def test_skew_is_cross_product(angle):
    a, b = np.array([1.0, 2, angle]), np.array([-0.5, 0.3, 2])
    np.testing.assert_allclose(r.skew(a) @ b, np.cross(a, b))


@pytest.mark.parametrize("angle", [1e-9, 3e-6, 0.01, 1.0, 3.0])
def test_rotation_angle_of_axis_angle_rotations(angle):
    """The angle of R_a^T R_b for R_b = R_a Rot(axis, angle), exact at every size."""
    rng = np.random.default_rng(3)
    axis = rng.normal(size=(5, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    Ra = r.quaternion_to_matrix(r.rotation_vector_to_quaternion(rng.normal(size=(5, 3))))
    Rd = r.quaternion_to_matrix(r.rotation_vector_to_quaternion(axis * angle))
    got = r.rotation_angle(Ra, Ra @ Rd)
    np.testing.assert_allclose(got, angle, rtol=1e-7, atol=1e-15)
    np.testing.assert_allclose(r.rotation_angle(Rd), angle, rtol=1e-7, atol=1e-15)
