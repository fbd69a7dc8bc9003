"""Properties of the transform core (hypothesis, derandomised) and hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from handeye_cli.core import se3
from handeye_cli.errors import InputError

settings.register_profile("handeye", deadline=None, derandomize=True, max_examples=60)
settings.load_profile("handeye")

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
quat = arrays(np.float64, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 0.1)
vec3 = arrays(np.float64, 3, elements=st.floats(-2.0, 2.0))
rotvec = arrays(np.float64, 3, elements=st.floats(-1.8, 1.8))  # |v| < pi


@st.composite
def transforms(draw):
    return se3.make_T(se3.matrix_from_quat_xyzw(draw(quat)), draw(vec3))


@given(transforms())
def test_inverse_of_inverse_and_inverse_composes_to_identity(T):
    np.testing.assert_allclose(se3.invert_T(se3.invert_T(T)), T, atol=1e-12)
    np.testing.assert_allclose(se3.compose(T, se3.invert_T(T)), np.eye(4), atol=1e-12)


@given(transforms(), transforms(), transforms())
def test_composition_is_associative_and_inverts_in_reverse(a, b, c):
    np.testing.assert_allclose(
        se3.compose(se3.compose(a, b), c), se3.compose(a, se3.compose(b, c)), atol=1e-12
    )
    np.testing.assert_allclose(se3.invert_T(a @ b), se3.invert_T(b) @ se3.invert_T(a), atol=1e-12)


@given(transforms(), arrays(np.float64, (5, 3), elements=st.floats(-3.0, 3.0)))
def test_apply_matches_homogeneous_product(T, points):
    homogeneous = np.c_[points, np.ones(5)] @ T.T
    np.testing.assert_allclose(se3.apply_T(T, points), homogeneous[:, :3], atol=1e-12)


@given(quat)
def test_quaternion_round_trip(q):
    R = se3.matrix_from_quat_xyzw(q)
    assert se3.orthonormality_error(R) < 1e-12 and np.linalg.det(R) > 0
    q2 = se3.quat_xyzw_from_matrix(R)
    qn = q / np.linalg.norm(q)
    assert q2[3] >= 0
    # q and -q are one rotation; with w = 0 either sign is canonical
    assert min(np.abs(q2 - qn).max(), np.abs(q2 + qn).max()) < 1e-12
    np.testing.assert_allclose(se3.matrix_from_quat_xyzw(q2), R, atol=1e-12)


@given(quat)
def test_quaternions_agree_with_scipy(q):
    from scipy.spatial.transform import Rotation

    np.testing.assert_allclose(se3.matrix_from_quat_xyzw(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


@given(rotvec)
def test_rotvec_round_trip_and_angle(v):
    R = se3.matrix_from_rotvec(v)
    np.testing.assert_allclose(se3.rotvec_from_matrix(R), v, atol=1e-10)
    assert se3.rotation_angle(R) == pytest.approx(np.linalg.norm(v), abs=1e-12)


def test_small_angles_are_not_floored():
    # an arccos of the trace floors near 4e-8 rad (docs/errors.md#rotation-error)
    for angle in (1e-12, 1e-9, 3e-8):
        R = se3.matrix_from_rotvec(np.array([0.0, angle, 0.0]))
        assert se3.rotation_angle(R) == pytest.approx(angle, rel=1e-6)


def test_half_turn_is_exact():
    R = se3.Rz(np.pi)
    np.testing.assert_allclose(np.abs(se3.rotvec_from_matrix(R)), [0, 0, np.pi], atol=1e-12)


@given(quat, quat, st.floats(0.0, 1.0))
def test_slerp_stays_on_the_geodesic(q0, q1, s):
    R0, R1 = se3.matrix_from_quat_xyzw(q0), se3.matrix_from_quat_xyzw(q1)
    Rs = se3.slerp(R0, R1, s)
    total = se3.rotation_distance(R0, R1)
    # along the geodesic: distances from both ends add up to the whole
    assert se3.rotation_distance(R0, Rs) == pytest.approx(s * total, abs=1e-9)
    assert se3.rotation_distance(Rs, R1) == pytest.approx((1 - s) * total, abs=1e-9)


def test_interpolate_T_end_points_and_midpoint():
    T0 = se3.make_T(np.eye(3), [0.0, 0.0, 0.0])
    T1 = se3.make_T(se3.Rz(np.pi / 2), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(se3.interpolate_T(T0, T1, 0.0), T0, atol=1e-15)
    np.testing.assert_allclose(se3.interpolate_T(T0, T1, 1.0), T1, atol=1e-15)
    np.testing.assert_allclose(
        se3.interpolate_T(T0, T1, 0.5), se3.make_T(se3.Rz(np.pi / 4), [0.5, 1, 1.5]), atol=1e-15
    )


@given(quat, arrays(np.float64, (6, 3), elements=st.floats(-0.05, 0.05)))
def test_average_of_perturbed_rotations_is_near_the_centre(q, noise):
    R = se3.matrix_from_quat_xyzw(q)
    # symmetric perturbations average out exactly on the chordal mean
    perturbed = np.stack([R @ se3.matrix_from_rotvec(v) for v in np.concatenate([noise, -noise])])
    mean = se3.average_rotations(perturbed)
    assert se3.rotation_distance(mean, R) < 1e-3
    assert se3.orthonormality_error(mean) < 1e-12


def test_average_of_identical_rotations_is_that_rotation():
    R = se3.matrix_from_rotvec(np.array([0.3, -0.2, 1.1]))
    np.testing.assert_allclose(se3.average_rotations(np.stack([R] * 4)), R, atol=1e-14)


@given(
    arrays(np.float64, (3, 3), elements=st.floats(-1.0, 1.0)).filter(lambda M: abs(np.linalg.det(M)) > 0.05)
)
def test_projection_onto_SO3_is_a_rotation_and_idempotent(M):
    R = se3.project_to_SO3(M)
    assert se3.orthonormality_error(R) < 1e-12 and np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(se3.project_to_SO3(R), R, atol=1e-12)


def test_euler_conventions_by_hand():
    a, b, c = np.deg2rad([30.0, 20.0, 10.0])
    # KUKA A, B, C: R = Rz(A) Ry(B) Rx(C), intrinsic Z-Y'-X''
    np.testing.assert_allclose(se3.matrix_from_euler([a, b, c], "ZYX"), se3.Rz(a) @ se3.Ry(b) @ se3.Rx(c))
    # Fanuc W, P, R: fixed axes x then y then z: R = Rz(R) Ry(P) Rx(W)
    np.testing.assert_allclose(se3.matrix_from_euler([c, b, a], "xyz"), se3.Rz(a) @ se3.Ry(b) @ se3.Rx(c))
    # a hand-computed value: Rz(90 deg) maps x to y
    np.testing.assert_allclose(
        se3.matrix_from_euler([np.pi / 2, 0, 0], "ZYX") @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )
    with pytest.raises(InputError, match="Euler sequence"):
        se3.matrix_from_euler([0, 0, 0], "ZyX")


def test_quat_from_wxyz_reorders():
    np.testing.assert_array_equal(se3.quat_xyzw_from_wxyz([1.0, 0.1, 0.2, 0.3]), [0.1, 0.2, 0.3, 1.0])


def test_check_se3_cleans_tiny_errors_and_refuses_large_ones():
    T = se3.make_T(se3.Rz(0.3), [0.1, 0.2, 0.3])
    nudged = T.copy()
    nudged[0, 1] += 1e-8
    cleaned = se3.check_se3(nudged, "base_T_flange")
    assert se3.orthonormality_error(cleaned[:3, :3]) < 1e-14
    bad = T.copy()
    bad[0, 1] += 0.01
    with pytest.raises(InputError, match=r"base_T_flange: rotation not orthonormal \(\|R\^T R - I\| = "):
        se3.check_se3(bad, "base_T_flange")
    stack = np.stack([T, T, bad])
    with pytest.raises(InputError, match=r"base_T_flange\[2\]"):
        se3.check_se3(stack, "base_T_flange")
    nan = T.copy()
    nan[1, 3] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        se3.check_se3(nan, "cam_T_target")
    with pytest.raises(InputError, match=r"expected shape \(4, 4\), got \(3, 4\)"):
        se3.check_se3(T[:3], "cam_T_target")
    reflection = T.copy()
    reflection[:3, 2] *= -1
    with pytest.raises(InputError, match="reflection"):
        se3.check_se3(reflection, "X")


@given(transforms())
def test_log_exp_round_trip(T):
    v = se3.log_se3(T)
    if np.linalg.norm(v[:3]) < np.pi - 1e-6:
        np.testing.assert_allclose(se3.exp_se3(v), T, atol=1e-10)


def test_stacks_keep_their_shape():
    rng = np.random.default_rng(0)
    T = se3.make_T(se3.random_rotation(rng, 7), rng.normal(size=(7, 3)))
    assert se3.invert_T(T).shape == (7, 4, 4)
    assert se3.quat_xyzw_from_matrix(T[:, :3, :3]).shape == (7, 4)
    assert se3.rotvec_from_matrix(T[:, :3, :3]).shape == (7, 3)
    assert se3.apply_T(T, rng.normal(size=(7, 5, 3))).shape == (7, 5, 3)
    np.testing.assert_allclose(se3.invert_T(T)[3], se3.invert_T(T[3]))


# --- every converter against scipy.spatial.transform.Rotation (issue 9, item 4) ----------------

SEQUENCES = [a + b + c for a in "xyz" for b in "xyz" for c in "xyz" if a != b and b != c]  # 12 kinds
SEQUENCES += [s.upper() for s in SEQUENCES]  # and each intrinsic: 24
angles3 = arrays(np.float64, 3, elements=st.floats(-np.pi, np.pi))
# near a half turn the rotation vector's sign is a choice: compare those through their matrices
angle_rotvec = arrays(np.float64, 3, elements=st.floats(-3.2, 3.2))


def _scipy():
    from scipy.spatial.transform import Rotation

    return Rotation


def test_the_sequences_are_scipys_24():
    assert len(set(SEQUENCES)) == 24


@given(quat)
def test_matrix_to_quaternion_agrees_with_scipy(q):
    R = _scipy().from_quat(q).as_matrix()
    expected = _scipy().from_matrix(R).as_quat(canonical=True)  # w >= 0, as ours
    got = se3.quat_xyzw_from_matrix(R)
    # with w = 0 both signs are canonical
    assert min(np.abs(got - expected).max(), np.abs(got + expected).max()) < 1e-12
    if expected[3] > 1e-9:
        np.testing.assert_allclose(got, expected, atol=1e-12)


@given(quat)
def test_w_first_quaternions_agree_with_scipy_scalar_first(q):
    R = se3.matrix_from_quat_xyzw(se3.quat_xyzw_from_wxyz(q))  # q read as [w, x, y, z]
    np.testing.assert_allclose(R, _scipy().from_quat(q, scalar_first=True).as_matrix(), atol=1e-12)
    wxyz = _scipy().from_matrix(R).as_quat(canonical=True, scalar_first=True)
    np.testing.assert_allclose(se3.matrix_from_quat_xyzw(se3.quat_xyzw_from_wxyz(wxyz)), R, atol=1e-12)


@given(angle_rotvec)
def test_rotation_vectors_agree_with_scipy(v):
    Rotation = _scipy()
    np.testing.assert_allclose(se3.matrix_from_rotvec(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-12)
    R = Rotation.from_rotvec(v).as_matrix()
    mine, theirs = se3.rotvec_from_matrix(R), Rotation.from_matrix(R).as_rotvec()
    angle = np.linalg.norm(theirs)
    assert np.linalg.norm(mine) == pytest.approx(angle, abs=1e-10)
    assert se3.rotation_angle(R) == pytest.approx(Rotation.from_matrix(R).magnitude(), abs=1e-10)
    if angle < np.pi - 1e-6:
        np.testing.assert_allclose(mine, theirs, atol=1e-10)
    else:  # a half turn: v and -v are one rotation
        assert min(np.abs(mine - theirs).max(), np.abs(mine + theirs).max()) < 1e-6
    np.testing.assert_allclose(se3.matrix_from_rotvec(mine), R, atol=1e-12)


@given(quat)
def test_rotation_vector_from_quaternion_agrees_with_scipy(q):
    Rotation = _scipy()
    theirs = Rotation.from_quat(q).as_rotvec()
    mine = se3.rotvec_from_quat_xyzw(q / np.linalg.norm(q))
    if np.linalg.norm(theirs) < np.pi - 1e-6:
        np.testing.assert_allclose(mine, theirs, atol=1e-10)
    np.testing.assert_allclose(se3.matrix_from_rotvec(mine), Rotation.from_quat(q).as_matrix(), atol=1e-12)


@given(st.floats(-2 * np.pi, 2 * np.pi))
def test_elementary_rotations_agree_with_scipy(a):
    for fn, axis in ((se3.Rx, "x"), (se3.Ry, "y"), (se3.Rz, "z")):
        np.testing.assert_allclose(fn(a), _scipy().from_euler(axis, a).as_matrix(), atol=1e-12)


@given(angles3, st.sampled_from(SEQUENCES))
def test_matrix_from_euler_agrees_with_scipy_for_every_sequence(angles, seq):
    expected = _scipy().from_euler(seq, angles).as_matrix()
    np.testing.assert_allclose(se3.matrix_from_euler(angles, seq), expected, atol=1e-12)


@given(quat, st.sampled_from(SEQUENCES))
def test_euler_from_matrix_agrees_with_scipy_for_every_sequence(q, seq):
    R = se3.matrix_from_quat_xyzw(q)
    mine = se3.euler_from_matrix(R, seq)
    np.testing.assert_allclose(se3.matrix_from_euler(mine, seq), R, atol=1e-10)  # always a round trip
    theirs = _scipy().from_matrix(R).as_euler(seq)
    middle = theirs[1] if seq[0].lower() != seq[2].lower() else theirs[1] - np.pi / 2
    if abs(np.cos(middle)) > 1e-3:  # away from gimbal lock the angles are unique (-pi is pi): scipy's
        np.testing.assert_allclose(np.angle(np.exp(1j * (mine - theirs))), 0.0, atol=1e-9)
        assert np.all(np.abs(mine) <= np.pi)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_euler_from_matrix_at_gimbal_lock_rebuilds_the_rotation(seq):
    proper = seq[0].lower() == seq[2].lower()
    for middle in (0.0, np.pi) if proper else (np.pi / 2, -np.pi / 2):
        R = se3.matrix_from_euler([0.7, middle, -0.4], seq)
        angles = se3.euler_from_matrix(R, seq)
        assert angles[1] == pytest.approx(middle, abs=1e-7) and angles[2] == 0.0  # scipy: the last is 0
        np.testing.assert_allclose(se3.matrix_from_euler(angles, seq), R, atol=1e-12)


def test_euler_from_matrix_by_hand_and_on_stacks():
    # KUKA A, B, C = 30, 20, 10 deg back from R = Rz(A) Ry(B) Rx(C)
    R = se3.Rz(np.deg2rad(30)) @ se3.Ry(np.deg2rad(20)) @ se3.Rx(np.deg2rad(10))
    np.testing.assert_allclose(np.rad2deg(se3.euler_from_matrix(R, "ZYX")), [30, 20, 10], atol=1e-12)
    # Fanuc W, P, R (fixed x, y, z) of the same rotation: reversed
    np.testing.assert_allclose(np.rad2deg(se3.euler_from_matrix(R, "xyz")), [10, 20, 30], atol=1e-12)
    stack = se3.random_rotation(np.random.default_rng(3), 9).reshape(3, 3, 3, 3)
    assert se3.euler_from_matrix(stack, "ZYZ").shape == (3, 3, 3)
    with pytest.raises(InputError, match="Euler sequence"):
        se3.euler_from_matrix(np.eye(3), "XYY")


@given(transforms())
def test_log_se3_agrees_with_scipy_rotvec(T):
    v = se3.log_se3(T)
    np.testing.assert_allclose(v[3:], T[:3, 3], atol=0)
    np.testing.assert_allclose(_scipy().from_rotvec(v[:3]).as_matrix(), T[:3, :3], atol=1e-12)
