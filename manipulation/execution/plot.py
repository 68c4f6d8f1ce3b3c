"""A PNG of the task errors over time (``manip execute --plot``)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from manipulation.io import write_atomic


def plot_trace(trace, path: str | Path, title: str = "", holes: dict | None = None) -> None:
    """Transition task position and orientation errors and the posture error, with the
    segment boundaries as vertical lines and each recovery's alarm as a red one; with ``holes``
    (a visit task's :class:`~manipulation.execution.report.HoleResult` by handle), a panel of
    each hole's tool-tip and axis errors against their tolerances. Written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(trace.t)
    if holes:
        fig = plt.figure(figsize=(9, 9.5))
        grid = fig.add_gridspec(4, 1, height_ratios=(1, 1, 1, 1.3))
        axes = [fig.add_subplot(grid[0])]
        axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in (1, 2)]
        _plot_holes(fig.add_subplot(grid[3]), holes)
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
