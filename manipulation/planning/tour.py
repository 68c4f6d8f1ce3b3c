r"""The order of a visit task: a small travelling-salesman problem on estimated transit
durations.

Nodes are the handles to visit, plus the home configuration (index ``n``) the tour
starts from. ``cost[a, b]`` is the estimated duration of the transit from the stand-off of
``a`` to that of ``b`` (:func:`transit_estimate`). With ``return_home`` the tour is
closed (back to ``n``), otherwise it is an open path from ``n``.

- up to :data:`EXACT_UP_TO` handles, Held-Karp's dynamic programme, exact:
  :math:`D(S, j) = \min_{i \in S \setminus \{j\}} D(S \setminus \{j\}, i) + c_{ij}`,
  :math:`D(\{j\}, j) = c_{nj}`, in :math:`O(2^n n^2)` (10 handles: 10^5 steps);
- beyond, nearest neighbour from home, then 2-opt (reverse a stretch of the tour while
  that shortens it) to a local optimum: no optimality guarantee, typically within a few
  per cent of it on such small instances.
"""

from __future__ import annotations

import numpy as np

from manipulation.planning.timing import Limits

EXACT_UP_TO = 10


def transit_estimate(qa: np.ndarray, qb: np.ndarray, limits: Limits) -> float:
    r"""Rest-to-rest duration of the straight joint move from ``qa`` to ``qb`` (robot
    joints), the slowest joint deciding: a trapezoid, or a triangle when too short to reach
    the cruise velocity, :math:`t = \max(2\sqrt{d/a},\ d/v + v/a)`."""
    d = np.abs(np.asarray(qb, float) - np.asarray(qa, float))
    v, a = limits.velocity, limits.acceleration
    t = np.where(d * a >= v * v, d / v + v / a, 2.0 * np.sqrt(d / a))
    return float(np.max(t, initial=0.0))


def tour_cost(order: list[int], cost: np.ndarray, return_home: bool) -> float:
    """Sum of the legs of ``order`` from home (the last index of ``cost``)."""
    home = len(cost) - 1
    stops = [home] + list(order) + ([home] if return_home else [])
    return float(sum(cost[a, b] for a, b in zip(stops, stops[1:])))


def shortest_order(cost: np.ndarray, return_home: bool) -> list[int]:
    """The visiting order of least :func:`tour_cost`: exact up to :data:`EXACT_UP_TO`
    handles, nearest neighbour + 2-opt beyond."""
    n = len(cost) - 1
    if n <= 1:
        return list(range(n))
    if n <= EXACT_UP_TO:
        return _held_karp(cost, return_home)
    return _two_opt(_nearest_neighbour(cost), cost, return_home)


def _held_karp(cost: np.ndarray, return_home: bool) -> list[int]:
    n = len(cost) - 1
    home = n
    full = (1 << n) - 1
    best = np.full((1 << n, n), np.inf)
    parent = np.full((1 << n, n), -1, dtype=int)
    for j in range(n):
        best[1 << j, j] = cost[home, j]
    for subset in range(1, full + 1):
        for j in range(n):
            if not subset >> j & 1 or not np.isfinite(best[subset, j]):
                continue
            for k in range(n):
                if subset >> k & 1:
                    continue
                nxt = subset | 1 << k
                c = best[subset, j] + cost[j, k]
                if c < best[nxt, k]:
                    best[nxt, k], parent[nxt, k] = c, j
    closing = cost[:n, home] if return_home else np.zeros(n)
    last = int(np.argmin(best[full] + closing))
    order, subset = [], full
    while last >= 0:
        order.append(last)
        subset, last = subset & ~(1 << last), int(parent[subset, last])
    return order[::-1]


def _nearest_neighbour(cost: np.ndarray) -> list[int]:
    n = len(cost) - 1
    left, at, order = set(range(n)), n, []
    while left:
        at = min(left, key=lambda k: (cost[at, k], k))
        left.remove(at)
        order.append(at)
    return order


def _two_opt(order: list[int], cost: np.ndarray, return_home: bool) -> list[int]:
    best, best_cost = list(order), tour_cost(order, cost, return_home)
    improved = True
    while improved:
        improved = False
        for i in range(len(best) - 1):
            for k in range(i + 1, len(best)):
                trial = best[:i] + best[i:k + 1][::-1] + best[k + 1:]
                c = tour_cost(trial, cost, return_home)
                if c < best_cost - 1e-12:
                    best, best_cost, improved = trial, c, True
    return best
