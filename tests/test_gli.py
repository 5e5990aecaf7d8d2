"""Tests of topoik_robot.gli: values, conventions, invariances, quadrature, derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from topoik_robot.errors import PoseError
from topoik_robot.gli import (
    GLIPlan,
    _segment_pair_gli_kl,
    gli,
    gli_vector,
    segment_pair_gli,
)

BODY_CURVES = [[0, 1, 2, 3, 4, 5, 6], [7, 8, 9, 10, 11], [12, 13, 14, 15, 16],
               [17, 18, 19, 20, 21], [22, 23, 24, 25, 26]]
HYP = settings(deadline=None, max_examples=40,
               suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(min_value=0, max_value=2**32 - 1)

# closed unit square in the xy plane, counter-clockwise seen from +z
SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]], float)
# a closed loop rising (+z) through the square's interior and coming back down outside
LOOP = np.array([[0.5, 0.5, -1], [0.5, 0.5, 1], [2, 0.5, 1], [2, 0.5, -1], [0.5, 0.5, -1]],
                float)


# ------------------------------------------------------------------------ helpers
def quadrature_gli(curve_a: np.ndarray, curve_b: np.ndarray, n: int = 48) -> float:
    """Eq. 1 of the paper by Gauss-Legendre quadrature (n x n nodes per segment pair)."""
    x, w = np.polynomial.legendre.leggauss(n)
    s, ws = (x + 1.0) / 2.0, w / 2.0
    total = 0.0
    for r1, r2 in zip(curve_a[:-1], curve_a[1:], strict=True):
        g1 = r1 + s[:, None] * (r2 - r1)
        for r3, r4 in zip(curve_b[:-1], curve_b[1:], strict=True):
            g2 = r3 + s[:, None] * (r4 - r3)
            diff = g1[:, None, :] - g2[None, :, :]
            integrand = (diff @ np.cross(r2 - r1, r4 - r3)) / np.linalg.norm(diff, axis=-1) ** 3
            total += ws @ integrand @ ws
    return total / (4.0 * math.pi)


def min_distance(curve_a: np.ndarray, curve_b: np.ndarray, n: int = 60) -> float:
    """Approximate minimum distance between two polylines (dense sampling)."""
    s = np.linspace(0.0, 1.0, n)[:, None]

    def sample(c: np.ndarray) -> np.ndarray:
        return np.concatenate([a + s * (b - a) for a, b in zip(c[:-1], c[1:], strict=True)])

    pa, pb = sample(curve_a), sample(curve_b)
    return float(np.sqrt(((pa[:, None] - pb[None]) ** 2).sum(-1)).min())


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def humanoid_points(rng: np.random.Generator) -> np.ndarray:
    """27 points: a 1.7 m tall torso curve (7) and four limb curves (5 each), jittered."""
    torso = np.stack([np.zeros(7), np.zeros(7), np.linspace(0.95, 1.7, 7)], axis=1)
    pts = [torso]
    for side in (-1.0, 1.0):  # arms from the shoulders
        start = np.array([0.0, 0.2 * side, 1.45])
        d = np.array([0.05, 0.15 * side, -0.12])
        pts.append(start + np.arange(5)[:, None] * d)
    for side in (-1.0, 1.0):  # legs from the hips
        start = np.array([0.0, 0.1 * side, 0.9])
        d = np.array([0.03, 0.01 * side, -0.21])
        pts.append(start + np.arange(5)[:, None] * d)
    p = np.concatenate(pts)
    return p + rng.normal(scale=0.08, size=p.shape)


def random_curve(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    return np.cumsum(rng.normal(scale=scale, size=(n, 3)), axis=0)


# ------------------------------------------------------------------------ values
def test_check_value_and_sign_convention():
    r = [np.array(v, float) for v in ([0, 0, 0], [1, 0, 0], [0.3, -0.5, 0.4], [0.6, 0.7, 0.2])]
    value = segment_pair_gli(*r)
    assert value == pytest.approx(-0.268674, abs=5e-7)
    assert value == pytest.approx(float(_segment_pair_gli_kl(*r)), abs=1e-12)
    assert value == pytest.approx(quadrature_gli(np.stack(r[:2]), np.stack(r[2:])), abs=1e-10)
    assert gli(np.stack(r[:2]), np.stack(r[2:])) == pytest.approx(value, abs=1e-15)


def test_linked_squares_right_handed_is_plus_one():
    assert gli(SQUARE, LOOP) == pytest.approx(1.0, abs=1e-12)
    assert gli(LOOP, SQUARE) == pytest.approx(1.0, abs=1e-12)


def test_linked_squares_sign_flips():
    mirror = np.array([1.0, 1.0, -1.0])
    assert gli(SQUARE * mirror, LOOP * mirror) == pytest.approx(-1.0, abs=1e-12)  # mirrored
    assert gli(SQUARE[::-1], LOOP) == pytest.approx(-1.0, abs=1e-12)  # one reversed
    assert gli(SQUARE[::-1], LOOP[::-1]) == pytest.approx(1.0, abs=1e-12)  # both reversed


def test_linked_unit_squares_perpendicular():
    a = SQUARE
    b = np.array([[0.5, 0.5, 0], [0.5, 1.5, 0], [0.5, 1.5, 1], [0.5, 0.5, 1], [0.5, 0.5, 0]])
    b = b + [0.0, -0.25, -0.5]  # second unit square, threading the first
    assert abs(gli(a, b)) == pytest.approx(1.0, abs=1e-12)
    assert gli(a * [-1, 1, 1], b * [-1, 1, 1]) == pytest.approx(-gli(a, b), abs=1e-12)


def test_far_apart_curves_near_zero():
    rng = np.random.default_rng(1)
    a = random_curve(rng, 8, 0.3)
    b = random_curve(rng, 6, 0.3) + [1000.0, 0.0, 0.0]
    assert abs(gli(a, b)) < 1e-6
    # small but accurate: relative agreement with quadrature even far apart
    for dist in (10.0, 100.0, 1e4):
        b = random_curve(rng, 4, 0.5) + [dist, 0.3, 0.1]
        ref = quadrature_gli(a, b, n=24)
        assert gli(a, b) == pytest.approx(ref, rel=1e-9)
    # closed and unlinked: exactly 0 up to rounding, whatever the distance
    sq2 = SQUARE + [3.0, 0.5, 0.2]
    assert abs(gli(SQUARE, sq2)) < 1e-12


def test_unlinked_closed_curves_zero():
    rng = np.random.default_rng(2)
    for _ in range(5):
        a = np.vstack([c := random_curve(rng, 7, 0.5), c[:1]])
        b = np.vstack([d := random_curve(rng, 5, 0.5) + [5.0, 0.0, 0.0], d[:1]])
        assert abs(gli(a, b)) < 1e-12


@HYP
@given(seeds)
def test_symmetry(seed):
    rng = np.random.default_rng(seed)
    a, b = random_curve(rng, rng.integers(2, 8)), random_curve(rng, rng.integers(2, 8))
    # observed and asserted: the GLI is symmetric (not antisymmetric) in its arguments,
    # and antisymmetric under reversing one curve
    assert gli(a, b) == pytest.approx(gli(b, a), abs=1e-12)
    assert gli(a[::-1], b) == pytest.approx(-gli(a, b), abs=1e-12)


@HYP
@given(seeds, st.floats(-50, 50), st.floats(-50, 50), st.floats(-50, 50),
       st.floats(0.01, 100.0))
def test_invariance_rotation_translation_scaling(seed, tx, ty, tz, scale):
    rng = np.random.default_rng(seed)
    a, b = random_curve(rng, 6), random_curve(rng, 5)
    rot = random_rotation(rng)
    ref = gli(a, b)
    assert gli(a @ rot.T, b @ rot.T) == pytest.approx(ref, abs=1e-9)
    shift = np.array([tx, ty, tz])
    assert gli(a + shift, b + shift) == pytest.approx(ref, abs=1e-9)
    assert gli(scale * a, scale * b) == pytest.approx(ref, abs=1e-9)
    # a reflection (improper rotation) flips the sign
    assert gli(a * [1, 1, -1], b * [1, 1, -1]) == pytest.approx(-ref, abs=1e-9)


@HYP
@given(seeds)
def test_matches_quadrature_of_eq1(seed):
    rng = np.random.default_rng(seed)
    a = random_curve(rng, int(rng.integers(2, 6)), 0.6)
    b = random_curve(rng, int(rng.integers(2, 6)), 0.6) + rng.normal(scale=0.7, size=3)
    assume(min_distance(a, b) > 0.25)
    assert gli(a, b) == pytest.approx(quadrature_gli(a, b), abs=1e-5)


def test_matches_quadrature_many_fixed_cases():
    rng = np.random.default_rng(3)
    checked = 0
    while checked < 20:
        a, b = random_curve(rng, 4, 0.5), random_curve(rng, 4, 0.5) + rng.normal(size=3)
        if min_distance(a, b) < 0.2:
            continue
        assert gli(a, b) == pytest.approx(quadrature_gli(a, b), abs=1e-8)
        checked += 1


def test_matches_literal_klenin_langowski():
    rng = np.random.default_rng(4)
    r = rng.normal(size=(4, 2000, 3))
    np.testing.assert_allclose(segment_pair_gli(*r), _segment_pair_gli_kl(*r), atol=1e-11)


def test_sign_changes_when_one_segment_passes_through_the_other():
    r1, r2 = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    r3, r4 = np.array([0.4, -0.5, 0.0]), np.array([0.6, 0.5, 0.0])
    for eps in (1e-1, 1e-3, 1e-6):
        up = float(segment_pair_gli(r1, r2, r3 + [0, 0, eps], r4 + [0, 0, eps]))
        down = float(segment_pair_gli(r1, r2, r3 - [0, 0, eps], r4 - [0, 0, eps]))
        assert np.sign(up) == -np.sign(down) != 0
        assert up == pytest.approx(-down, abs=1e-12)  # mirror images
    # close to the crossing the GLI jumps by 1 (the solid angle by 4 pi)
    assert up - down == pytest.approx(-1.0, abs=1e-5)
    assert float(segment_pair_gli(r1, r2, r3, r4)) == 0.0  # exactly crossing: degenerate


DEGENERATE = {
    "coplanar crossing": [[0, 0, 0], [1, 0, 0], [0.5, -1, 0], [0.5, 1, 0]],
    "coplanar apart": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 2, 0]],
    "touching at end": [[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 1]],
    "touching in middle": [[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 1, 1]],
    "zero length": [[0, 0, 0], [0, 0, 0], [0.5, -1, 0.3], [0.5, 1, 0.2]],
    "both zero length": [[0, 0, 0], [0, 0, 0], [1, 1, 1], [1, 1, 1]],
    "colinear overlapping": [[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [2, 0, 0]],
    "colinear apart": [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]],
    "identical": [[0, 0, 0], [1, 2, 3], [0, 0, 0], [1, 2, 3]],
    "reversed identical": [[0, 0, 0], [1, 2, 3], [1, 2, 3], [0, 0, 0]],
    "all one point": [[1, 1, 1]] * 4,
    "parallel": [[0, 0, 0], [1, 0, 0], [0, 1, 1], [1, 1, 1]],
}


@pytest.mark.parametrize("name", sorted(DEGENERATE))
@pytest.mark.parametrize("rotated", [False, True])
def test_degenerate_pairs_are_zero_and_finite(name, rotated):
    pts = np.array(DEGENERATE[name], float)
    if rotated:  # in general position, where rounding makes coplanarity inexact
        pts = pts @ random_rotation(np.random.default_rng(5)).T + [0.3, -0.2, 0.7]
    assert float(segment_pair_gli(*pts)) == 0.0
    plan = GLIPlan([[0, 1]], [[2, 3]])
    value, jac = plan.value_and_jacobian(pts)
    assert value[0] == 0.0
    assert np.isfinite(jac).all()


def test_coplanar_non_crossing_pair_has_true_gradient():
    pts = np.array(DEGENERATE["parallel"], float)
    plan = GLIPlan([[0, 1]], [[2, 3]])
    _, jac = plan.value_and_jacobian(pts)
    h = 1e-6
    fd = np.zeros_like(jac)
    for p in range(4):
        for c in range(3):
            d = np.zeros_like(pts)
            d[p, c] = h
            fd[0, p, c] = (plan.value(pts + d)[0] - plan.value(pts - d)[0]) / (2 * h)
    assert np.abs(jac).max() > 1e-3  # value 0 here, but not its gradient
    np.testing.assert_allclose(jac, fd, atol=1e-7)


# ------------------------------------------------------------------------ plans
def test_plan_pairs_and_attributes():
    plan = GLIPlan(BODY_CURVES)
    assert plan.pairs == [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (1, 3), (1, 4),
                          (2, 3), (2, 4), (3, 4)]
    assert plan.n_pairs == 10 and plan.n_points == 27
    assert plan.n_segment_pairs == 4 * 6 * 4 + 6 * 4 * 4 == 192
    chairs = [[27 + 3 * k, 28 + 3 * k, 29 + 3 * k] for k in range(10)]
    cross = GLIPlan(BODY_CURVES, chairs)
    assert cross.n_pairs == 50 and cross.n_points == 57
    assert cross.pairs[:3] == [(0, 0), (0, 1), (0, 2)] and cross.pairs[10] == (1, 0)


def test_plan_values_equal_per_pair_gli():
    rng = np.random.default_rng(6)
    pts = humanoid_points(rng)
    plan = GLIPlan(BODY_CURVES)
    expected = [gli(pts[BODY_CURVES[i]], pts[BODY_CURVES[j]]) for i, j in plan.pairs]
    np.testing.assert_allclose(plan.value(pts), expected, atol=1e-13)
    np.testing.assert_allclose(gli_vector(pts, BODY_CURVES), expected, atol=1e-13)
    assert np.abs(expected).max() > 1e-3  # not trivially zero


def test_cross_plan_row_major_against_gli():
    rng = np.random.default_rng(7)
    body = humanoid_points(rng)
    obj = [rng.normal(size=(int(rng.integers(2, 6)), 3)) * 0.4 + [0.3, 0, 1.0]
           for _ in range(4)]
    pts = np.concatenate([body, *obj])
    start, obj_curves = 27, []
    for o in obj:
        obj_curves.append(list(range(start, start + len(o))))
        start += len(o)
    plan = GLIPlan(BODY_CURVES, obj_curves)
    expected = [gli(body[BODY_CURVES[i]], obj[j]) for i in range(5) for j in range(4)]
    np.testing.assert_allclose(plan.value(pts), expected, atol=1e-13)


def test_plan_with_shared_vertices_and_extra_points():
    rng = np.random.default_rng(8)
    pts = rng.normal(size=(12, 3))
    curves = [[0, 1, 2, 3], [3, 4, 5], [6, 1, 7, 8], [9, 10, 0]]  # curves share points
    plan = GLIPlan(curves)
    assert plan.n_segment_pairs < sum(
        (len(curves[i]) - 1) * (len(curves[j]) - 1) for i, j in plan.pairs)
    expected = [gli(pts[curves[i]], pts[curves[j]]) for i, j in plan.pairs]
    np.testing.assert_allclose(plan.value(pts), expected, atol=1e-13)
    values, jac = plan.value_and_jacobian(pts)
    assert np.isfinite(jac).all() and jac.shape == (6, 12, 3)
    assert np.all(jac[:, 11] == 0.0)  # point 11 is on no curve


def test_plan_without_pairs():
    plan = GLIPlan([[0, 1, 2]])
    assert plan.n_pairs == 0
    assert plan.value(np.zeros((3, 3))).shape == (0,)
    v, j = plan.value_and_jacobian(np.zeros((4, 3, 3)))
    assert v.shape == (4, 0) and j.shape == (4, 0, 3, 3)


def finite_difference_jacobian(plan: GLIPlan, pts: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences, all coordinates at once as one batch."""
    n = pts.size
    steps = np.eye(n).reshape(n, *pts.shape) * h
    plus = plan.value(pts[None] + steps)
    minus = plan.value(pts[None] - steps)
    return ((plus - minus) / (2 * h)).T.reshape((plan.n_pairs,) + pts.shape)


@HYP
@given(seeds)
def test_jacobian_matches_central_differences_humanoid(seed):
    rng = np.random.default_rng(seed)
    pts = humanoid_points(rng)
    plan = GLIPlan(BODY_CURVES)
    values, jac = plan.value_and_jacobian(pts)
    np.testing.assert_allclose(values, plan.value(pts), atol=1e-15)
    fd = finite_difference_jacobian(plan, pts)
    scale = 1.0 + np.abs(jac).max()
    assert np.abs(jac - fd).max() <= 1e-6 * scale


@HYP
@given(seeds)
def test_jacobian_matches_central_differences_random(seed):
    rng = np.random.default_rng(seed)
    curves = [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9, 10, 11]]
    pts = rng.normal(size=(12, 3))
    assume(all(min_distance(pts[curves[i]], pts[curves[j]]) > 0.05
               for i in range(3) for j in range(i + 1, 3)))
    plan = GLIPlan(curves)
    _, jac = plan.value_and_jacobian(pts)
    fd = finite_difference_jacobian(plan, pts, h=1e-7)
    scale = 1.0 + np.abs(jac).max()
    assert np.abs(jac - fd).max() <= 1e-5 * scale


def test_jacobian_invariances():
    rng = np.random.default_rng(9)
    pts = humanoid_points(rng)
    _, jac = GLIPlan(BODY_CURVES).value_and_jacobian(pts)
    # translation invariance: gradients sum to 0; rotation invariance: torques sum to 0;
    # scale invariance: the gradient is orthogonal to the points (about any origin)
    assert np.abs(jac.sum(axis=1)).max() < 1e-12
    assert np.abs(np.cross(pts, jac).sum(axis=1)).max() < 1e-12
    assert np.abs((jac * pts).sum(axis=(1, 2))).max() < 1e-12


def test_batch_equals_per_pose():
    rng = np.random.default_rng(10)
    plan = GLIPlan(BODY_CURVES)
    batch = np.stack([humanoid_points(rng) for _ in range(70)])  # > 2 chunks
    values, jac = plan.value_and_jacobian(batch)
    assert values.shape == (70, 10) and jac.shape == (70, 10, 27, 3)
    np.testing.assert_allclose(plan.value(batch), values, atol=1e-15)
    for b in (0, 31, 32, 33, 69):
        v1, j1 = plan.value_and_jacobian(batch[b])
        np.testing.assert_allclose(values[b], v1, atol=1e-14)
        np.testing.assert_allclose(jac[b], j1, atol=1e-12)
    grid = batch[:6].reshape(2, 3, 27, 3)
    v2, j2 = plan.value_and_jacobian(grid)
    np.testing.assert_allclose(v2.reshape(6, 10), values[:6], atol=1e-15)
    np.testing.assert_allclose(j2.reshape(6, 10, 27, 3), jac[:6], atol=1e-15)
    np.testing.assert_allclose(gli_vector(grid, BODY_CURVES), v2, atol=1e-15)


def test_pose_value_and_jacobian_equals_checked_call():
    """The unchecked one-pose entry point (for the solver's per-frame call) gives the same
    numbers as value_and_jacobian, also for a plan over a larger points array."""
    rng = np.random.default_rng(12)
    pts = humanoid_points(rng)
    plan = GLIPlan(BODY_CURVES)
    v, j = plan.pose_value_and_jacobian(pts)
    v_ref, j_ref = plan.value_and_jacobian(pts)
    np.testing.assert_array_equal(v, v_ref)
    np.testing.assert_array_equal(j, j_ref)
    # the same curves over shuffled points with extras: same values, jac on those points
    perm = rng.permutation(40)
    big = rng.normal(size=(40, 3))
    big[perm[:27]] = pts
    remapped = GLIPlan([[int(perm[i]) for i in c] for c in BODY_CURVES])
    v2, j2 = remapped.pose_value_and_jacobian(big)
    np.testing.assert_array_equal(v2, v_ref)
    np.testing.assert_array_equal(j2[:, perm[:27]], j_ref)
    assert not np.delete(j2, perm[:27], axis=1).any()
    empty = GLIPlan([[0, 1], [1, 2]])  # the only segment pair shares a point
    assert empty.pose_value_and_jacobian(pts)[1].shape == (1, 27, 3)


def test_gli_broadcasts_batches():
    rng = np.random.default_rng(11)
    a = rng.normal(size=(4, 5, 3))
    b = rng.normal(size=(6, 3))
    out = gli(a, b)
    assert out.shape == (4,)
    np.testing.assert_allclose(out, [gli(x, b) for x in a], atol=1e-15)
    r = rng.normal(size=(4, 3))
    vals = segment_pair_gli(r[0], r[1], rng.normal(size=(7, 3)), r[3])
    assert vals.shape == (7,)


# ------------------------------------------------------------------------ errors
@pytest.mark.parametrize("bad", [
    np.zeros((27, 2)), np.zeros(27), np.zeros((5, 3)), np.zeros((2, 27, 4)),
])
def test_bad_point_shapes_raise(bad):
    with pytest.raises(PoseError):
        GLIPlan(BODY_CURVES).value(bad)
    with pytest.raises(PoseError):
        GLIPlan(BODY_CURVES).value_and_jacobian(bad)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_points_raise(value):
    pts = humanoid_points(np.random.default_rng(12))
    pts[5, 1] = value
    with pytest.raises(PoseError, match="non-finite"):
        GLIPlan(BODY_CURVES).value(pts)
    with pytest.raises(PoseError, match="non-finite"):
        GLIPlan(BODY_CURVES).value_and_jacobian(pts[None])
    with pytest.raises(PoseError, match="non-finite"):
        gli(pts[:7], pts[7:12])
    with pytest.raises(PoseError):
        segment_pair_gli(pts[0], pts[1], pts[2], pts[5])


@pytest.mark.parametrize("curves", [
    [[0, 1], [2]],  # a curve with one vertex
    [[0, 1], []],
    [[0, -1], [2, 3]],  # negative index
    [[0, 1.5], [2, 3]],  # not an integer
    [[[0, 1]], [2, 3]],  # not 1-D
    [0, 1, 2],  # not a sequence of curves
    "abc",
])
def test_bad_curves_raise(curves):
    with pytest.raises(PoseError):
        GLIPlan(curves)


def test_index_out_of_range_raises():
    plan = GLIPlan(BODY_CURVES, [[27, 28, 30]])
    assert plan.n_points == 31
    with pytest.raises(PoseError, match="out of range"):
        plan.value(np.zeros((30, 3)))
    with pytest.raises(PoseError, match="out of range"):
        gli_vector(np.zeros((26, 3)), BODY_CURVES)


def test_gli_bad_inputs_raise():
    with pytest.raises(PoseError, match="at least 2 vertices"):
        gli(np.zeros((1, 3)), np.ones((3, 3)))
    with pytest.raises(PoseError):
        gli(np.zeros((4, 2)), np.ones((3, 2)))
    with pytest.raises(PoseError):
        gli(np.zeros(3), np.ones((3, 3)))
    with pytest.raises(PoseError):
        gli(np.zeros((2, 4, 3)), np.ones((3, 4, 3)))  # batch shapes do not broadcast
    with pytest.raises(PoseError):
        segment_pair_gli(np.zeros(2), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError):  # PoseError is a ValueError
        gli([[0, 0, "x"], [1, 1, 1]], np.ones((3, 3)))


def test_degenerate_batch_equals_per_pose():
    rot = random_rotation(np.random.default_rng(13))
    cases = [np.array(v, float) for v in DEGENERATE.values()]
    cases += [c @ rot.T + [0.3, -0.2, 0.7] for c in cases]
    rng = np.random.default_rng(14)
    cases += [rng.normal(size=(4, 3)) for _ in range(5)]  # and some regular pairs
    batch = np.stack(cases)
    plan = GLIPlan([[0, 1]], [[2, 3]])
    values, jac = plan.value_and_jacobian(batch)
    assert np.isfinite(jac).all()
    assert np.all(values[:-5] == 0.0) and np.all(values[-5:] != 0.0)
    for b, pts in enumerate(cases):
        v1, j1 = plan.value_and_jacobian(pts)
        np.testing.assert_allclose(values[b], v1, atol=1e-15)
        np.testing.assert_allclose(jac[b], j1, atol=1e-12)
