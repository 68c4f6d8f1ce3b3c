"""A PNG of the task errors over time (``manip execute --plot``)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from manipulation.io import write_atomic


def plot_trace(trace, path: str | Path, title: str = "") -> None:
    """Transition task position and orientation errors and the posture error, with the
    segment boundaries as vertical lines and each recovery's alarm as a red one; written
    atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(trace.t)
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
