"""What a planner tried, for the report when it fails (and the progress bar while it runs)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class Diagnostics:
    """Counts per transition: attempts, projection failures, collision failures (a
    waypoint or a path in collision), and the deepest state a planner reached (the state
    with the most transitions behind it on the way to the goal); waypoints that
    ``planner.visibility`` rejected, per state and reason."""

    tried: Counter = field(default_factory=Counter)
    projection_failures: Counter = field(default_factory=Counter)
    collision_failures: Counter = field(default_factory=Counter)
    visibility_rejections: Counter = field(default_factory=Counter)  # why a waypoint did not see its marker
    deepest_state: str = ""
    deepest_depth: int = -1
    iterations: int = 0
    nodes: int = 0

    def reached(self, state: str, depth: int) -> None:
        if depth > self.deepest_depth:
            self.deepest_depth, self.deepest_state = depth, state

    def report(self, limit: int = 12) -> str:
        """One paragraph: what was tried, where it failed, what to try."""
        names = set(self.tried) | set(self.projection_failures) | set(self.collision_failures)
        rows = sorted(names, key=lambda t: (-self.tried[t] - self.projection_failures[t] - self.collision_failures[t], t))[:limit]
        lines = [f"  {t}: {self.tried[t]} tried, {self.projection_failures[t]} projection failures, "
                 f"{self.collision_failures[t]} collision failures" for t in rows]
        worst_collision = max(self.collision_failures.values(), default=0)
        worst_projection = max(self.projection_failures.values(), default=0)
        hints = []
        if self.visibility_rejections:  # first: without them the waypoints would have been kept
            hints.append("the required cameras do not see their markers from the waypoints solved: move the camera, "
                         "relax planner.visibility (max_angle, margin, min_side) or clear the line of sight")
        if not names:
            hints.append("the time ran out before any transition was tried: give a longer --timeout")
        elif worst_projection >= worst_collision:
            hints.append("projections fail most: check that the handles can be reached by the grippers (joint limits, "
                         "robot base pose) and that goal placements lie on contact surfaces")
        else:
            hints.append("collisions reject most attempts: give the robot room (move obstacles or objects apart, "
                         "lower handle clearances or the preplacement distance)")
        if names:
            hints.append("a longer --timeout or another --seed may also find a plan")
        deepest = f"deepest state reached: '{self.deepest_state}' after {self.deepest_depth} transitions. " if self.deepest_state else ""
        body = "\n".join(lines) if lines else "  (no transition was tried)"
        return f"{deepest}Transitions tried:\n{body}\n{self.visibility_report(limit)}What to try: " + "; ".join(hints) + "."

    def visibility_report(self, limit: int = 12) -> str:
        """``visibility rejected N waypoints:`` and the reasons, most frequent first; empty if none."""
        total = sum(self.visibility_rejections.values())
        if not total:
            return ""
        rows = "".join(f"\n  {why}: {n}" for why, n in self.visibility_rejections.most_common(limit))
        return f"visibility rejected {total} waypoint{'s' if total > 1 else ''}:{rows}\n"
