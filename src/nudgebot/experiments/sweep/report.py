"""A sweep's report: ``report.md`` with its figures (PNG) — success rate against force and against the
push's angle to the planned motion, latency histograms, and a top view of where the failures were."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from nudgebot.experiments.sweep.cases import CaseConfig

FORCE_BINS_N = 6
ANGLE_BINS_DEG = np.arange(0.0, 181.0, 30.0)  # (7,) bin edges
_FAILURE_COLOURS = {"wrong_target": "tab:red", "missed": "tab:orange", "incomplete": "tab:purple",
                    "false_correction": "black", "error": "tab:gray"}


def _rate_by_bin(values: np.ndarray, success: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per bin of ``edges`` (B + 1,): the success fraction (B,) (NaN where empty) and the count (B,)."""
    index = np.clip(np.digitize(values, edges) - 1, 0, len(edges) - 2)
    counts = np.bincount(index, minlength=len(edges) - 1)
    hits = np.bincount(index, weights=success.astype(float), minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, hits / np.maximum(counts, 1), np.nan), counts


def _rate_plot(plt, values, success, edges, xlabel: str, path: Path) -> Path:
    rate, counts = _rate_by_bin(values, success, edges)
    centres, width = (edges[:-1] + edges[1:]) / 2.0, np.diff(edges)
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    ax.bar(centres, np.nan_to_num(rate), width=width * 0.9, color="tab:green")
    for x, r, n in zip(centres, rate, counts):
        if n:
            ax.text(x, min(np.nan_to_num(r), 1.0) + 0.02, f"n={n}", ha="center", fontsize=7)
    ax.set_ylim(0.0, 1.12)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("corrected")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _latency_plot(plt, mass: list[float], commit: list[float], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    top = max(mass + commit + [1.0])
    bins = np.linspace(0.0, top, 30)
    ax.hist(mass, bins=bins, alpha=0.6, label="belief mass > 0.5")
    ax.hist(commit, bins=bins, alpha=0.6, label="correction committed")
    ax.set_xlabel("after the push began (s)")
    ax.set_ylabel("corrected pushes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _map_plot(plt, rows: list[dict], path: Path) -> Path:
    """Top view, base frame: every push's intended attractor (light), failures marked at their
    intended (pushes) or planned (bumps) attractor, an arrow from the planned one for failed pushes."""
    layout = CaseConfig().layout
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    angles = np.radians(np.linspace(-layout.half_angle_deg, layout.half_angle_deg, 100))  # (100,) rad
    for radius in layout.radius_m:
        ax.plot(radius * np.cos(angles), radius * np.sin(angles), color="0.8", lw=1)
    ax.plot([0.0], [0.0], "ks", ms=6)
    pushes = [r for r in rows if r["kind"] == "push" and "layout" in r]
    xy = np.array([r["layout"]["intended_attractor"][:2] for r in pushes]).reshape(-1, 2)  # (n, 2) m
    ax.scatter(xy[:, 0], xy[:, 1], s=6, color="tab:green", alpha=0.3, label="push target")
    for outcome, colour in _FAILURE_COLOURS.items():
        failed = [r for r in rows if r["outcome"] == outcome and "layout" in r]
        if not failed:
            continue
        for r in failed:
            at = r["layout"]["intended_attractor"] or r["layout"]["planned_attractor"]
            ax.scatter(at[0], at[1], s=30, color=colour, marker="x" if r["kind"] == "bump" else "o")
            if r["kind"] == "push":
                p = r["layout"]["planned_attractor"]
                ax.annotate("", xy=at[:2], xytext=p[:2], arrowprops={"arrowstyle": "->", "color": colour, "lw": 0.8})
            ax.annotate(r["case"], at[:2], fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.scatter([], [], color=colour, label=outcome.replace("_", " "))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, base frame)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _table_line(row: dict) -> str:
    layout = row.get("layout") or {}
    what = row.get("error") or ", ".join(f"{a} → {b}" for a, b in row.get("corrections", [])) or "no correction"
    actions = ", ".join(f"{a}: {o}" for a, o in row.get("actions", []))
    return (f"| {row['case']} | {row['outcome']} | {layout.get('planned', '')} | {layout.get('intended') or ''} | "
            f"{row.get('force_n', '')} | {row.get('angle_deg', '')} | {what} | {actions} | "
            f"{row.get('final_error_m', '')} |")


def write_report(summary: dict, rows: list[dict], out: str | Path) -> Path:
    """``out/report.md`` and its figures (force.png, angle.png, latency.png, failures.png)."""
    import matplotlib

    matplotlib.use("Agg")  # headless: files only
    import matplotlib.pyplot as plt

    folder = Path(out)
    pushes = [r for r in rows if r["kind"] == "push" and r["outcome"] != "error"]
    success = np.array([r["outcome"] == "corrected" for r in pushes], dtype=bool)
    figures = []
    if pushes:
        forces = np.array([r["force_n"] for r in pushes])
        lo, hi = CaseConfig().push_force_n
        edges = np.linspace(min(lo, forces.min()), max(hi, forces.max()), FORCE_BINS_N + 1)
        figures.append(("success rate against the push's peak force",
                        _rate_plot(plt, forces, success, edges, "peak force asked (N)", folder / "force.png")))
        angles = np.array([math.nan if r["angle_deg"] is None else r["angle_deg"] for r in pushes])
        seen = ~np.isnan(angles)
        figures.append(("success rate against the angle between the push and the planned motion",
                        _rate_plot(plt, angles[seen], success[seen], ANGLE_BINS_DEG,
                                   "angle to the planned direction (deg)", folder / "angle.png")))
    corrected = [r for r in pushes if r["outcome"] == "corrected"]
    mass = [r["mass_latency_s"] for r in corrected if r["mass_latency_s"] is not None]
    commit = [r["commit_latency_s"] for r in corrected if r["commit_latency_s"] is not None]
    figures.append(("latency of corrected pushes", _latency_plot(plt, mass, commit, folder / "latency.png")))
    figures.append(("failures over the layout, top view", _map_plot(plt, rows, folder / "failures.png")))
    lines = [f"# Sweep: {summary['pushes']} pushes, {summary['bumps']} bumps (seed {summary.get('seed')})", ""]
    if summary.get("interrupted"):
        lines += [f"Interrupted: {summary['cases_done']} of {summary['cases_total']} cases finished.", ""]
    rate = summary["success_rate"]
    lines += ["| figure | value |", "|---|---|",
              f"| pushes corrected | {summary['corrected']} / {summary['pushes']}"
              f" ({'–' if rate is None else f'{100 * rate:.1f} %'}) |",
              f"| wrong target / missed / incomplete | {summary['wrong_target']} / {summary['missed']} / "
              f"{summary['incomplete']} |",
              f"| false corrections on bumps | {summary['false_corrections']} / {summary['bumps']} |",
              f"| bumps whose action did not complete | {summary['bumps_incomplete']} |",
              f"| errors | {summary['errors']} |",
              f"| belief mass > 0.5, p50 / p95 | {summary['mass_latency_s']['p50']} / "
              f"{summary['mass_latency_s']['p95']} s |",
              f"| correction committed, p50 / p95 | {summary['commit_latency_s']['p50']} / "
              f"{summary['commit_latency_s']['p95']} s |",
              f"| wall time | {summary['wall_time_s']} s ({summary['engine']}, {summary['workers']} workers, "
              f"{summary['cases_per_min']} cases/min) |", ""]
    for title, path in figures:
        lines += [f"## {title[0].upper()}{title[1:]}", "", f"![{title}]({path.name})", ""]
    failing = sorted((r for r in rows if r["outcome"] not in ("corrected", "ok")), key=lambda r: r["case"])
    if failing:
        lines += ["## Failing cases", "", "| case | outcome | planned | intended | force (N) | angle (deg) | "
                  "corrections / error | actions | final error (m) |", "|---|---|---|---|---|---|---|---|---|"]
        lines += [_table_line(r) for r in failing]
        lines.append("")
    path = folder / "report.md"
    path.write_text("\n".join(lines))
    return path
