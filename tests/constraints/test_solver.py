"""The Newton solver on systems that go wrong: a non-finite Jacobian or error is a failed
step or a failed projection, never a NaN configuration and never a RuntimeWarning."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np

from manipulation.constraints.solver import SolverSettings, _finite_step, hierarchical_step, solve


class _Quadratic:
    """e(q) = q - target on R^n; ``poison(q)`` says where the Jacobian is NaN."""

    def __init__(self, target: np.ndarray, poison=lambda q: False, error_poison=lambda q: False):
        self.target, self.poison, self.error_poison = target, poison, error_poison

    def start(self, q):
        return np.array(q, dtype=float)

    def levels(self, q, jacobian):
        e = q - self.target
        if self.error_poison(q):
            e = np.full_like(e, np.nan)
        J = np.eye(q.size)
        if self.poison(q):
            J = np.full_like(J, np.nan)
        return [(e, J)]

    def jacobians(self, q, levels):
        return self.levels(q, jacobian=True)

    def step(self, q, delta):
        return q + delta

    def saturated(self, q, delta):
        return None


def _solve_without_warnings(problem, q0):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return solve(problem, q0, q0.size, SolverSettings())


def test_a_regular_system_converges():
    result = _solve_without_warnings(_Quadratic(np.ones(3)), np.zeros(3))
    assert result.success and np.allclose(result.q, 1.0, atol=1e-4)


def test_a_nan_jacobian_is_a_failed_projection_with_a_finite_configuration():
    result = _solve_without_warnings(_Quadratic(np.ones(3), poison=lambda q: True), np.zeros(3))
    assert not result.success and result.status == "stalled"
    assert np.isfinite(result.q).all()


def test_a_non_finite_error_at_the_start_fails_at_once():
    result = _solve_without_warnings(_Quadratic(np.ones(2), error_poison=lambda q: True), np.zeros(2))
    assert not result.success and result.status == "non_finite" and result.iterations == 0


def test_a_nan_error_after_a_step_is_not_accepted():
    result = _solve_without_warnings(_Quadratic(np.ones(2), error_poison=lambda q: q[0] > 0.5), np.zeros(2))
    assert not result.success and np.isfinite(result.q).all() and result.q[0] <= 0.5


def test_the_single_level_solve_of_a_singular_system_prints_no_warning():
    # an exactly singular normal matrix (zero rows and no damping) reaches the raw gufunc;
    # in a fresh process, as a user's terminal sees it (pytest resets warning filters)
    code = (
        "import numpy as np\n"
        "from manipulation.constraints.solver import hierarchical_step\n"
        "step = hierarchical_step([(np.ones(2), np.zeros((2, 2)))], 0.0, 2)\n"
        "assert not np.isfinite(step).all()\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.stderr == ""


def test_a_nearly_satisfied_level_with_redundant_rows_gets_a_finite_step():
    # two equal rows with large entries: an absolute damping of 1e-12 vanishes in rounding
    A = np.array([[1000.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])  # normal matrix 1e6: half an ulp > 1e-12
    levels = [(np.array([1e-3, 1e-3]), A)]
    with np.errstate(invalid="ignore"):  # pytest resets the solver module's warning filter
        assert not np.isfinite(hierarchical_step(levels, 1e-12, 3)).all()
        step = _finite_step(levels, [1e-12], 3)
    assert step is not None
    assert np.allclose(A @ step, [-1e-3, -1e-3], atol=1e-9)
