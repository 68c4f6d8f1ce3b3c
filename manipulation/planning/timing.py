r"""Time parameterization of a segment (a piecewise geodesic path) under joint velocity
and acceleration limits, from rest to rest; the geometric path is kept.

Along piece :math:`i` (straight, :math:`q = q_i \oplus \sigma\, d_i`, :math:`d_i` the unit
direction of the robot joints' tangent, :math:`\sigma` the arc length in joint space)
the joint velocities are :math:`d_i \dot\sigma` and the accelerations :math:`d_i \ddot\sigma`,
so the limits are exactly

.. math:: \dot\sigma \le c_i = \min_j \frac{v_j}{|d_{ij}|}, \qquad
          |\ddot\sigma| \le \alpha_i = \min_j \frac{a_j}{|d_{ij}|}.

At the corner between pieces :math:`i-1` and :math:`i` the joint velocity jumps by
:math:`\dot\sigma\,(d_i - d_{i-1})`; it is bounded by what the acceleration limit gives in
``corner_time`` seconds, :math:`\dot\sigma \le \min_j a_j \tau / |d_{ij} - d_{i-1,j}|`, so
that nearly collinear pieces (projected paths) are crossed at speed and sharp corners
almost at rest. This is the problem TOPP-RA solves, specialised to straight pieces where it
has a closed form: a forward pass (accelerate at :math:`\alpha`), a backward pass
(decelerate), and a trapezoidal or triangular speed profile per piece.

The output adds waypoints on the same straight pieces (``pinocchio.interpolate``), no
more than ``sample_dt`` seconds apart, each with its exact time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass(frozen=True)
class Limits:
    velocity: np.ndarray  # (n_robot,) rad/s or m/s
    acceleration: np.ndarray  # (n_robot,)
    corner_time: float = 0.01
    sample_dt: float = 0.05


def _piece_profile(length: float, w0: float, w1: float, cap: float, accel: float) -> tuple[float, float, float, float]:
    """(peak speed, accel-phase length, cruise length, decel-phase length) of the fastest
    profile from speed ``w0`` to ``w1`` over ``length`` (``w0``, ``w1`` feasible)."""
    peak = min(cap, np.sqrt(max(0.0, (2 * accel * length + w0 * w0 + w1 * w1) / 2)))
    peak = max(peak, w0, w1)
    la = (peak * peak - w0 * w0) / (2 * accel)
    ld = (peak * peak - w1 * w1) / (2 * accel)
    scale = min(1.0, length / (la + ld)) if la + ld > 0 else 1.0
    la, ld = la * scale, ld * scale
    return peak, la, max(0.0, length - la - ld), ld


def _distance_at(t: float, w0: float, accel: float) -> float:
    return w0 * t + 0.5 * accel * t * t


def _time_of_phase(d: float, w0: float, w1: float) -> float:
    return 2 * d / (w0 + w1) if w0 + w1 > 0 else 0.0


def parameterize(model: pin.Model, waypoints: np.ndarray, robot: slice, limits: Limits) -> tuple[np.ndarray, np.ndarray]:
    """``(waypoints', times)``: the same path with waypoints added on its pieces, and the
    time of each (the first at 0, the last when the segment comes to rest)."""
    waypoints = np.asarray(waypoints, dtype=float)
    if len(waypoints) < 2:
        return waypoints.copy(), np.zeros(len(waypoints))
    deltas = np.array([pin.difference(model, a, b) for a, b in zip(waypoints[:-1], waypoints[1:])])
    rv = np.arange(model.nv)[tangent_slice(model, robot)]
    lengths = np.linalg.norm(deltas[:, rv], axis=1)
    keep = lengths > 1e-12
    if not keep.any():
        return waypoints[[0, -1]].copy(), np.zeros(2)
    # pieces where the robot does not move (the object moves alone: never in a valid
    # plan) carry no time; drop them with their end waypoints merged
    idx = np.concatenate(([0], np.flatnonzero(keep) + 1))
    waypoints = waypoints[idx]
    deltas, lengths = deltas[keep][:, rv], lengths[keep]
    dirs = deltas / lengths[:, None]
    with np.errstate(divide="ignore"):
        caps = np.min(limits.velocity / np.abs(dirs), axis=1)
        accels = np.min(limits.acceleration / np.abs(dirs), axis=1)
    n = len(lengths)
    corner = np.zeros(n + 1)  # speed limits at the vertices; rest at both ends
    for k in range(1, n):
        jump = np.abs(dirs[k] - dirs[k - 1])
        with np.errstate(divide="ignore"):
            corner[k] = min(np.min(limits.acceleration * limits.corner_time / jump), caps[k - 1], caps[k])
    w = corner.copy()
    for k in range(n):  # forward: reachable accelerating
        w[k + 1] = min(w[k + 1], np.sqrt(w[k] ** 2 + 2 * accels[k] * lengths[k]))
    for k in range(n - 1, -1, -1):  # backward: stoppable decelerating
        w[k] = min(w[k], np.sqrt(w[k + 1] ** 2 + 2 * accels[k] * lengths[k]))
    out_q, out_t = [waypoints[0]], [0.0]
    t0 = 0.0
    for k in range(n):
        qs, ts = _sample_piece(model, waypoints[k], waypoints[k + 1], lengths[k], w[k], w[k + 1], caps[k], accels[k], limits.sample_dt)
        out_q.extend(qs)
        out_t.extend(t0 + t for t in ts)
        t0 = out_t[-1]
    return np.array(out_q), np.array(out_t)


def tangent_slice(model: pin.Model, robot: slice) -> slice:
    """Tangent columns of the robot joints (the configuration slots ``robot`` are 1-dof joints)."""
    first = robot.stop
    for j in model.joints[1:]:
        if j.idx_q == first:
            return slice(0, j.idx_v)
    return slice(0, model.nv)


def _sample_piece(model, qa, qb, length, w0, w1, cap, accel, dt):
    """Waypoints on ``qa -> qb`` (excluding ``qa``) with their times from the piece's start."""
    peak, la, lc, ld = _piece_profile(length, w0, w1, cap, accel)
    ta = _time_of_phase(la, w0, peak)
    tc = lc / peak if peak > 0 else 0.0
    td = _time_of_phase(ld, peak, w1)
    total = ta + tc + td
    count = max(1, int(np.ceil(total / dt)))
    qs, ts = [], []
    for i in range(1, count + 1):
        t = total * i / count
        if t <= ta:
            d = _distance_at(t, w0, accel)
        elif t <= ta + tc:
            d = la + peak * (t - ta)
        else:
            d = la + lc + _distance_at(t - ta - tc, peak, -accel)
        s = 1.0 if i == count else min(1.0, max(0.0, d / length))
        qs.append(pin.interpolate(model, qa, qb, s))
        ts.append(t)
    return qs, ts


def limits_of(model: pin.Model, robot: slice, velocity_scale: float, max_acceleration: float) -> Limits:
    """The problem's limits on the robot joints: ``model.velocityLimit`` scaled, one acceleration."""
    cols = tangent_slice(model, robot)
    v = np.asarray(model.velocityLimit[cols], dtype=float) * velocity_scale
    v = np.where(np.isfinite(v) & (v > 0), v, 1.0)
    return Limits(v, np.full(len(v), float(max_acceleration)))
