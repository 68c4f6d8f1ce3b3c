"""The order of a visit task: Held-Karp is exact (against every permutation), 2-opt
never does worse than the nearest neighbour it starts from."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from manipulation.planning.timing import Limits
from manipulation.planning.tour import EXACT_UP_TO, _nearest_neighbour, shortest_order, tour_cost, transit_estimate


def _random_costs(n: int, seed: int, symmetric: bool = True) -> np.ndarray:
    rng = np.random.default_rng(seed)
    points = rng.uniform(-1, 1, (n + 1, 3))
    c = np.linalg.norm(points[:, None] - points[None], axis=-1)
    if not symmetric:
        c = c * rng.uniform(0.5, 1.5, c.shape)
    return c


@pytest.mark.parametrize("return_home", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_held_karp_is_the_best_permutation(return_home: bool, seed: int) -> None:
    cost = _random_costs(7, seed, symmetric=seed % 2 == 0)
    order = shortest_order(cost, return_home)
    assert sorted(order) == list(range(7))
    best = min(tour_cost(list(p), cost, return_home) for p in itertools.permutations(range(7)))
    assert tour_cost(order, cost, return_home) == pytest.approx(best, abs=1e-12)


def test_two_opt_beyond_the_exact_size_improves_on_nearest_neighbour() -> None:
    n = EXACT_UP_TO + 6
    for seed in range(3):
        cost = _random_costs(n, seed)
        order = shortest_order(cost, True)
        assert sorted(order) == list(range(n))
        assert tour_cost(order, cost, True) <= tour_cost(_nearest_neighbour(cost), cost, True) + 1e-12


def test_points_on_a_line_are_visited_in_line() -> None:
    xs = np.array([0.3, 0.1, 0.4, 0.2, 0.0])  # the last is home
    cost = np.abs(xs[:, None] - xs[None])
    assert shortest_order(cost, False) == [1, 3, 0, 2]


def test_transit_estimate_is_the_slowest_joint_trapezoid() -> None:
    limits = Limits(np.array([1.0, 2.0]), np.array([2.0, 2.0]))
    # joint 0: 2 rad at 1 rad/s, 2 rad/s^2: cruise, 2 + 0.5 s; joint 1: 0.5 rad, a triangle
    assert transit_estimate(np.zeros(2), np.array([2.0, 0.5]), limits) == pytest.approx(2.5)
    assert transit_estimate(np.zeros(2), np.array([0.0, 0.5]), limits) == pytest.approx(2 * np.sqrt(0.25))
