"""The latent step's energy terms and constraints (paper eqs. 4-12), each on its own."""

import numpy as np
import pytest

from topoik_robot.latent import LatentSpace
from topoik_robot.terms import (
    GLI_UNIT,
    POSITION_UNIT,
    continuity_term,
    joint_limit_constraints,
    positional_constraints,
    style_term,
    topology_term,
)

RNG = np.random.default_rng(7)


def _energy(gram: np.ndarray, dl: np.ndarray) -> float:
    """||A dl + c||^2 from the Gram matrix of [A | c]."""
    v = np.append(dl, 1.0)
    return float(v @ gram @ v)


@pytest.mark.parametrize("term, unit", [(topology_term, GLI_UNIT),
                                        (continuity_term, POSITION_UNIT)])
def test_gram_terms_give_the_weighted_squared_residual(term, unit):
    rows = RNG.normal(size=(12, 6))  # [J | change], u = 5 unknowns
    dl = RNG.normal(size=5)
    w = 0.7
    residual = (rows[:, :5] @ dl + rows[:, 5]) * w / unit
    assert _energy(term(rows, w), dl) == pytest.approx(float(residual @ residual), rel=1e-12)


def test_continuity_translation_share_charges_only_part_of_the_move():
    """With share s, a whole-body horizontal move pays s of it, measured from ``moved``."""
    n_pts = 4
    jac = np.zeros((3 * n_pts, 3))  # unknowns: dx, dy, and one other
    jac[0::3, 0] = 1.0
    jac[1::3, 1] = 1.0
    jac[2::3, 2] = 1.0
    rows = np.hstack([jac, np.zeros((3 * n_pts, 1))])
    moved = np.array([0.2, -0.1])
    dl = np.array([0.05, 0.02, 0.0])
    full = _energy(continuity_term(rows, 1.0), dl)
    part = _energy(continuity_term(rows, 1.0, slice(0, 2), moved, share=0.25), dl)
    # each point moves by 0.25 dl - 0.75 moved in x and y
    expected = n_pts * np.sum((0.25 * dl[:2] - 0.75 * moved) ** 2) / POSITION_UNIT ** 2
    assert part == pytest.approx(expected, rel=1e-12)
    assert full == pytest.approx(n_pts * np.sum(dl[:2] ** 2) / POSITION_UNIT ** 2, rel=1e-12)


def test_style_term_is_the_diagonal_pull_to_the_centre():
    latent = np.array([1.0, -2.0, 0.5])
    scale = np.array([0.5, 2.0, 0.0])  # a zero-variance axis is floored, never divides by 0
    diag, rhs = style_term(latent, scale, 2.0)
    np.testing.assert_allclose(diag, (2.0 / np.array([0.5, 2.0, 1e-3])) ** 2)
    np.testing.assert_allclose(rhs, -diag * latent)
    dl = -latent  # the step to the centre zeroes the term: its gradient diag*(l+dl) = 0
    np.testing.assert_allclose(diag * dl - rhs, 0.0)


def test_positional_constraints_stack_the_targets():
    jac = RNG.normal(size=(2, 3, 4))
    pos, targets = RNG.normal(size=(2, 3)), RNG.normal(size=(2, 3))
    rows, values = positional_constraints(jac, pos, targets)
    assert rows.shape == (6, 4) and values.shape == (6,)
    np.testing.assert_array_equal(rows[3:6], jac[1])
    np.testing.assert_allclose(values[3:6], targets[1] - pos[1])


def test_joint_limit_rows_hold_the_violating_hinges_at_their_limits():
    samples = RNG.normal(size=(20, 5))
    space = LatentSpace.from_samples(samples, np.arange(20), 3)
    x = space.back_project(np.zeros(space.dim))
    hinge_x = np.array([1, 3, 4])
    lo, hi = x[hinge_x] - 0.1, x[hinge_x] + 0.1
    assert joint_limit_constraints(space, x, np.zeros(space.dim + 2), hinge_x, lo, hi,
                                   space.dim + 2) is None
    dl = np.zeros(space.dim + 2)
    dl[0] = 1.0  # pushes some hinges out of their +-0.1 rad box
    x_new = x[hinge_x] + space.basis[hinge_x] @ dl[:space.dim]
    over = (x_new > hi) | (x_new < lo)
    assert over.any()
    rows, values = joint_limit_constraints(space, x, dl, hinge_x, lo, hi, space.dim + 2)
    assert rows.shape == (int(over.sum()), space.dim + 2)
    np.testing.assert_array_equal(rows[:, space.dim:], 0.0)  # global unknowns untouched
    # a step meeting the rows lands each violating hinge exactly on its limit
    limit = np.clip(x_new[over], lo[over], hi[over])
    np.testing.assert_allclose(x[hinge_x[over]] + values, limit)
