import daqp
import numpy as np
import pytest

from topoik_robot.qp import solve_qp


def _problem(rng, n=20, m=15, active=5):
    j = rng.normal(size=(3 * n, n))
    h = j.T @ j + 1e-3 * np.eye(n)
    f = rng.normal(size=n) * 5
    a = rng.normal(size=(m, n))
    x_free = np.linalg.solve(h, -f)
    b = a @ x_free + rng.normal(size=m) * 0.5  # about half the rows violated at x_free
    b[active:] -= 10.0  # the rest slack
    lo, hi = np.full(n, -0.3), np.full(n, 0.3)
    return h, f, lo, hi, a, b


def _daqp(h, f, lo, hi, a, b):
    bu = np.concatenate([hi, np.full(b.size, 1e30)])
    bl = np.concatenate([lo, b])
    x, _, flag, _ = daqp.solve(h, f, a, bu, bl, np.zeros(bu.size, dtype=np.int32))
    assert flag == 1
    return np.asarray(x)


@pytest.mark.parametrize("seed", range(20))
def test_matches_daqp_and_satisfies_kkt(seed):
    rng = np.random.default_rng(seed)
    h, f, lo, hi, a, b = _problem(rng)
    x, soft = solve_qp(h, f, lo, hi, a, b)
    assert not soft
    assert (a @ x >= b - 1e-7).all() and (x >= lo - 1e-9).all() and (x <= hi + 1e-9).all()
    np.testing.assert_allclose(x, _daqp(h, f, lo, hi, a, b), atol=1e-6)


def test_no_active_constraint_is_the_unconstrained_minimizer():
    rng = np.random.default_rng(4)
    h, f, lo, hi, a, b = _problem(rng, active=0)
    x, _ = solve_qp(h, f, np.full(20, -1e3), np.full(20, 1e3), a, b)
    np.testing.assert_allclose(x, np.linalg.solve(h, -f), atol=1e-9)


def test_infeasible_rows_are_softened():
    n = 3
    h, f = np.eye(n), np.zeros(n)
    a = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    b = np.array([1.0, 1.0])  # x0 >= 1 and x0 <= -1: no point satisfies both
    x, soft = solve_qp(h, f, np.full(n, -5.0), np.full(n, 5.0), a, b)
    assert soft and np.isfinite(x).all()
