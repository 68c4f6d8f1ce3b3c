"""Random shortcuts inside one leaf: a sub-path of a segment is replaced by the straight
move between its ends (lifted or projected on the leaf, see ``leaf.py``) when that move
is valid and shorter. A shortcut never spans two segments, so it never crosses a
transition: the path stays in the leaf it was planned in."""

from __future__ import annotations

import numpy as np

from manipulation.planning.leaf import LeafMotion
from manipulation.planning.validation import SegmentValidator


def shortcut(waypoints: np.ndarray, motion: LeafMotion, validator: SegmentValidator,
             rng: np.random.Generator, attempts: int = 15, rigid: frozenset[int] = frozenset()) -> np.ndarray:
    """The path after up to ``attempts`` random shortcuts (deterministic given ``rng``).

    The first attempt is the whole path (a straight move often suffices), then random
    pairs of waypoints."""
    path = np.asarray(waypoints, dtype=float)
    for k in range(attempts):
        n = len(path)
        if n <= 2:
            break
        if k == 0:
            i, j = 0, n - 1
        else:
            i, j = sorted(rng.choice(n, size=2, replace=False))
            if j - i < 2:
                continue
        new = _valid_straight(path[i], path[j], motion, validator, rigid)
        if new is None or motion.length(new) >= motion.length(path[i:j + 1]) - 1e-9:
            continue
        path = np.vstack([path[:i], new, path[j + 1:]])
    return path


def _valid_straight(qa, qb, motion: LeafMotion, validator: SegmentValidator, rigid: frozenset[int]) -> np.ndarray | None:
    new = motion.straight(qa, qb)
    if new is None:
        return None
    return new if validator.is_valid_path(new, check_start=False, rigid=rigid) else None
