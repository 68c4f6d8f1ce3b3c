"""Random shortcuts inside one leaf: a sub-path of a segment is replaced by the straight
move between its ends (lifted or projected on the leaf, see ``leaf.py``) when that move
is valid and shorter. A shortcut never spans two segments, so it never crosses a
transition: the path stays in the leaf it was planned in."""

from __future__ import annotations

import numpy as np

from manipulation.planning.leaves.base import LeafMotion
from manipulation.planning.validation.segment import SegmentValidator


def shortcut(waypoints: np.ndarray, motion: LeafMotion, validator: SegmentValidator,
             rng: np.random.Generator, attempts: int = 15, rigid: frozenset[int] = frozenset(),
             whole_first: bool = True, slack: float = 0.0) -> np.ndarray:
    """The path after up to ``attempts`` random shortcuts (deterministic given ``rng``).

    The first attempt is the whole path (a straight move often suffices), then random
    pairs of waypoints; ``whole_first=False`` when the straight move between the ends is
    known to be invalid (the caller planned because it was), so that no attempt repeats it.
    ``slack`` > 0: an attempt whose sub-path is at most ``1 + slack`` times as long as the
    distance between its ends is given up before its straight move is made (no move between
    them is shorter than that distance, so it could save at most that fraction of the
    sub-path), for motions whose straight move costs a projection."""
    path = np.asarray(waypoints, dtype=float)
    for k in range(attempts):
        n = len(path)
        if n <= 2:
            break
        if k == 0 and whole_first:
            i, j = 0, n - 1
        else:
            i, j = sorted(rng.choice(n, size=2, replace=False))
            if j - i < 2:
                continue
        if slack > 0.0 and _nearly_straight(path[i:j + 1], motion, slack):
            continue
        new = _shorter_valid_straight(path[i:j + 1], motion, validator, rigid)
        if new is not None:
            path = np.vstack([path[:i], new, path[j + 1:]])
    return path


def _nearly_straight(sub: np.ndarray, motion: LeafMotion, slack: float) -> bool:
    """Whether ``sub`` is at most ``1 + slack`` times as long as the distance between its ends."""
    return motion.length(sub) <= (1.0 + slack) * motion.length(sub[[0, -1]])


def _shorter_valid_straight(sub: np.ndarray, motion: LeafMotion, validator: SegmentValidator,
                            rigid: frozenset[int]) -> np.ndarray | None:
    """The straight move between the ends of ``sub`` when it is on the leaf, shorter and
    valid. The length first: a collision check of a move that would not be kept is wasted;
    a projected move gives up at its first sample in collision. On a closed chain whose
    moves are refined (a plan's, not a lazy search's) the move is found lazily
    (``closed_chain.lazy_straight``): most attempts collide, and a coarse projection finds
    that for a fraction of the refined move's projections."""
    if motion.reduced is None and motion.refine_chords:
        from manipulation.planning.leaves.closed_chain import lazy_straight

        return lazy_straight(motion, sub[0], sub[-1], validator, rigid, shorter_than=motion.length(sub) - 1e-9)
    new = motion.straight(sub[0], sub[-1], validator.is_free)
    if new is None or motion.length(new) >= motion.length(sub) - 1e-9:
        return None
    return new if validator.is_valid_path(new, check_start=False, rigid=rigid) else None
