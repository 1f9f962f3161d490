"""Figures of a session, after the paper's Fig. 3 e–g.

(e) tracking error, (f) confidence, damping gain and resample rate, (g) posterior
mass per object — over time, with the person's pushes shaded.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nudgebot.session.trace import Trace  # noqa: E402

# Objects whose mass never exceeds this are drawn in grey, unlabelled.
_MINOR_MASS = 0.05


def _shade(ax, pushes: list[dict], t0: float, t1: float) -> None:
    for push in pushes:
        start, end = push["t_start"], push["t_end"] if push["t_end"] is not None else t1
        if end >= t0 and start <= t1:
            ax.axvspan(max(start, t0), min(end, t1), color="tab:red" if not push["bump"] else "tab:orange",
                       alpha=0.15, lw=0)


def plot_window(trace: Trace, summary: dict, path: Path, t0: float | None = None, t1: float | None = None,
                title: str | None = None) -> Path:
    """Three stacked panels over [t0, t1] (default: all of it)."""
    t = trace.column("t")
    if len(t) == 0:
        raise ValueError("empty trace")
    t0 = t[0] if t0 is None else t0
    t1 = t[-1] if t1 is None else t1
    keep = (t >= t0) & (t <= t1)
    tk = t[keep]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    ax = axes[0]
    ax.plot(tk, trace.column("error_trans_m_s")[keep], label="translation (m/s)", color="tab:blue")
    ax.plot(tk, trace.column("error_rot_rad_s")[keep], label="rotation (rad/s)", color="tab:purple", alpha=0.7)
    ax.set_ylabel("tracking error\n‖ẋ − ẋ_d‖")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"{summary.get('scenario', 'session')}: tracking, confidence and belief")
    ax = axes[1]
    ax.plot(tk, trace.column("confidence")[keep], label="confidence c", color="tab:green")
    ax.plot(tk, trace.column("resample_rate")[keep], label="resample rate r = 1 − c", color="tab:gray", ls="--")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("c, r")
    gain_ax = ax.twinx()
    gain_ax.plot(tk, trace.column("gain_trans")[keep], label="damping c·D(c) (N·s/m)", color="tab:brown", alpha=0.8)
    gain_ax.set_ylabel("damping (N·s/m)")
    lines = ax.get_legend_handles_labels()
    gains = gain_ax.get_legend_handles_labels()
    ax.legend(lines[0] + gains[0], lines[1] + gains[1], loc="lower right", fontsize=8)
    ax = axes[2]
    mass = trace.mass[keep]
    order = np.argsort(-mass.max(axis=0)) if mass.size else []
    for j in order:
        peak = mass[:, j].max() if mass.size else 0.0
        if peak > _MINOR_MASS:
            ax.plot(tk, mass[:, j], label=trace.objects[j], lw=1.8)
        else:
            ax.plot(tk, mass[:, j], color="0.8", lw=0.8)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("posterior mass")
    ax.set_xlabel("time (s)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="center right", fontsize=8)
    for axis in axes:
        _shade(axis, summary.get("pushes", []), t0, t1)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_session(trace: Trace, summary: dict, out_dir: str | Path) -> list[Path]:
    """The whole session, plus one zoomed figure per correction; returns the PNG paths."""
    out = Path(out_dir)
    paths = [plot_window(trace, summary, out / "session.png")]
    for i, correction in enumerate(summary.get("corrections", []), start=1):
        t0 = max(0.0, correction["t_push_start"] - 1.0)
        t1 = correction["t_detected"] + 2.0
        paths.append(plot_window(trace, summary, out / f"correction_{i}.png", t0, t1,
                                 title=f"correction {i}: {correction['from']} → {correction['to']}"))
    return paths
