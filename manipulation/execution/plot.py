"""A PNG of the task errors over time (``manip execute --plot``)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from manipulation.io import write_atomic


def _plot_stance(ax, robot: str, stance: dict) -> None:
    """The CoM's ground projection over the run inside the support polygon and the
    polygon shrunk by the margin, in the first foot's frame."""
    from manipulation.scene.balance import half_planes

    poly = np.asarray(stance["polygon"], dtype=float)
    closed = np.vstack([poly, poly[:1]])
    ax.plot(closed[:, 0], closed[:, 1], "k-", lw=1, label="support polygon")
    normals, offsets = half_planes(poly, stance["margin"])
    inner = _polygon_of(normals, offsets)
    if len(inner):
        ax.plot(np.r_[inner[:, 0], inner[:1, 0]], np.r_[inner[:, 1], inner[:1, 1]], "k--", lw=0.8,
                label=f"shrunk by {100 * stance['margin']:.0f} cm")
    com = np.asarray(stance["com"], dtype=float).reshape(-1, 3)
    sc = ax.scatter(com[:, 1], com[:, 2], c=com[:, 0], s=3, cmap="viridis")
    ax.figure.colorbar(sc, ax=ax, label="time (s)")
    ax.set_aspect("equal")
    ax.set_xlabel(f"x in {stance['frame']} (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.set_title(f"{robot}: centre of mass over the support polygon", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")


def _polygon_of(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Vertices of the convex polygon :math:`N p \\le b` (consecutive edges intersected)."""
    out = []
    for i in range(len(offsets)):
        j = (i - 1) % len(offsets)
        A = np.array([normals[j], normals[i]])
        if abs(np.linalg.det(A)) > 1e-12:
            out.append(np.linalg.solve(A, [offsets[j], offsets[i]]))
    return np.array(out)


def plot_trace(trace, path: str | Path, title: str = "", holes: dict | None = None) -> None:
    """Transition task position and orientation errors and the posture error, with the
    segment boundaries as vertical lines and each recovery's alarm as a red one; with ``holes``
    (a visit task's :class:`~manipulation.execution.report.HoleResult` by handle), a panel of
    each hole's tool-tip and axis errors against their tolerances; for each standing robot
    its CoM track over its support polygon. Written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(trace.t)
    stance = getattr(trace, "stance", None) or {}
    if holes or stance:
        # three error rows, one for the holes, two per standing robot
        heights = [1, 1, 1] + ([1.3] if holes else []) + [2] * len(stance)
        fig = plt.figure(figsize=(9, 7 + (2.5 if holes else 0) + 4 * len(stance)))
        grid = fig.add_gridspec(len(heights), 1, height_ratios=heights)
        axes = [fig.add_subplot(grid[0])]
        axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in (1, 2)]
        if holes:
            _plot_holes(fig.add_subplot(grid[3]), holes)
        for k, (robot, s) in enumerate(stance.items()):
            _plot_stance(fig.add_subplot(grid[3 + bool(holes) + k]), robot, s)
    else:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
    series = [(trace.transition_position, "transition position (m)"),
              (trace.transition_orientation, "transition orientation (rad)"),
              (trace.posture, "posture |q - q*(t)| (rad)")]
    for ax, (values, label) in zip(axes, series):
        ax.semilogy(t, np.maximum(np.asarray(values, dtype=float), 1e-7), lw=1)
        ax.set_ylabel(label, fontsize=8)
        for b in trace.boundaries:
            ax.axvline(b, color="0.7", lw=0.5)
        for k, r in enumerate(trace.recoveries):
            ax.axvline(r, color="tab:red", lw=1.2, ls="--", label="alarm" if k == 0 else None)
        for k, (a, b) in enumerate(zip(trace.recoveries, trace.resumed)):
            ax.axvspan(a, b, color="tab:red", alpha=0.08, label="stop, look, replan" if k == 0 else None)
        ax.grid(True, which="both", alpha=0.3)
    if trace.recoveries:
        axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("simulated time (s)")
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    write_atomic(path, buf.getvalue())


def _plot_holes(ax, holes: dict) -> None:
    """Bars of the tool-tip position error (mm, left axis) and the axis angle error (deg,
    right axis) of each hole, in the order visited, the 1 mm / 1 deg tolerance dashed."""
    from manipulation.execution.report import HOLE_ANGLE_TOLERANCE, HOLE_POSITION_TOLERANCE

    names = list(holes)
    x = np.arange(len(names))
    ax.bar(x - 0.2, [1000 * holes[n].position_error for n in names], 0.4, color="tab:blue", label="tip position (mm)")
    ax.axhline(1000 * HOLE_POSITION_TOLERANCE, color="tab:blue", ls="--", lw=0.8)
    ax.set_ylabel("tip position error (mm)", fontsize=8, color="tab:blue")
    right = ax.twinx()
    right.bar(x + 0.2, [np.degrees(holes[n].axis_error) for n in names], 0.4, color="tab:orange", label="axis (deg)")
    right.axhline(np.degrees(HOLE_ANGLE_TOLERANCE), color="tab:orange", ls="--", lw=0.8)
    right.set_ylabel("axis angle error (deg)", fontsize=8, color="tab:orange")
    ax.set_xticks(x, [n.split("/", 1)[-1] for n in names], fontsize=8)
    ax.set_title("each hole at the bottom of its insertion, in the simulated world (tolerance dashed)", fontsize=8)
    ax.set_ylim(bottom=0)
    right.set_ylim(bottom=0)
