"""The layout of the scaling benchmark, shared by our problem files and HPP's script
(plain Python: both venvs import it).

A UR3 at the origin and ``n`` spheres of radius 2 cm resting on the ground (centre at
z = 0.02), 25 degrees apart on an arc of radius 0.25 m centred on the robot's base and
facing +x; the goal puts each one 10 cm further out on the same ray (radius 0.35 m). Each
sphere must be picked and placed once; no goal spot is taken by another sphere, so the
order is free and there are n! orders of the n pick-and-place moves.
"""

from __future__ import annotations

from math import cos, pi, radians, sin

Z = 0.02
INIT_RADIUS, GOAL_RADIUS, STEP_DEG = 0.25, 0.35, 25.0
ARM = [pi / 6, -pi / 2, pi / 2, 0.0, 0.0, 0.0]  # init and goal posture, as in ur3_spheres


def angles(n: int) -> list[float]:
    return [radians(STEP_DEG * (i - (n - 1) / 2)) for i in range(n)]


def positions(n: int, radius: float) -> list[list[float]]:
    return [[round(radius * cos(a), 6), round(radius * sin(a), 6), Z] for a in angles(n)]


def init_positions(n: int) -> list[list[float]]:
    return positions(n, INIT_RADIUS)


def goal_positions(n: int) -> list[list[float]]:
    return positions(n, GOAL_RADIUS)
