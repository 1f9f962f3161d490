"""The figure of docs/scenarios.md "Where objects may stand": where an object of each category lets
the iiwa and the FR3 do every action its category allows, from above (objects on the table, z = 0)
and from the side (objects in front of the base, any height).

    python tools/reach_figure.py [--out docs/reach.png] [--step 0.03]
"""

from __future__ import annotations

import argparse
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nudgebot.robot.reach import why_unreachable_many  # noqa: E402
from nudgebot.task.actions import Verb, attractor_pose  # noqa: E402
from nudgebot.task.scene import kitchen  # noqa: E402

VERBS = {"A": (Verb.PICK, Verb.MOVE, Verb.TILT, Verb.UNTILT), "B": (Verb.PLACE, Verb.MOVE, Verb.TILT, Verb.UNTILT),
         "C": (Verb.MOVE,)}


def allowed(points: np.ndarray, category: str, arm: str) -> np.ndarray:
    """(N,) bool: an object of ``category`` at each of ``points`` (N, 3) m allows ``arm`` all its actions."""
    ok = np.ones(len(points), dtype=bool)
    for verb in VERBS[category]:
        poses = [attractor_pose(verb, p) for p in points]
        reasons = why_unreachable_many(np.array([p for p, _ in poses]), np.array([q for _, q in poses]), arm)
        ok &= np.array([r is None for r in reasons])
    return ok


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/reach.png")
    parser.add_argument("--step", type=float, default=0.03)
    args = parser.parse_args(argv)
    start = time.perf_counter()
    xs = np.arange(-0.9, 0.9 + 1e-9, args.step)
    top = np.array([(x, y, 0.0) for y in xs for x in xs])
    rs = np.arange(0.0, 0.95 + 1e-9, args.step)
    zs = np.arange(-0.25, 0.45 + 1e-9, args.step)
    side = np.array([(r, 0.0, z) for z in zs for r in rs])
    fig, axes = plt.subplots(2, 2, figsize=(11, 9), gridspec_kw={"width_ratios": [1.0, 1.1]})
    colours = {"A": "#d98c33", "B": "#5a73bf", "C": "#4cbf4c"}
    labels = {"A": "A (pick, move, tilt, untilt)", "B": "B (place, move, tilt, untilt)", "C": "C (move)"}
    for row, arm in enumerate(("iiwa", "fr3")):
        for col, (points, shape, extent) in enumerate(((top, (len(xs), len(xs)), (xs[0], xs[-1], xs[0], xs[-1])),
                                                        (side, (len(zs), len(rs)), (rs[0], rs[-1], zs[0], zs[-1])))):
            ax = axes[row, col]
            for category in ("C", "B", "A"):  # C's region is the widest: drawn first, A's on top
                mask = allowed(points, category, arm).reshape(shape)
                ax.contourf(np.linspace(extent[0], extent[1], shape[1]), np.linspace(extent[2], extent[3], shape[0]),
                            mask.astype(float), levels=[0.5, 1.5], colors=[colours[category]], alpha=0.45)
                ax.contour(np.linspace(extent[0], extent[1], shape[1]), np.linspace(extent[2], extent[3], shape[0]),
                           mask.astype(float), levels=[0.5], colors=[colours[category]], linewidths=1.2)
            ax.plot(0, 0, "ks", markersize=8)
            ax.set_aspect("equal")
            name = {"iiwa": "iiwa 14", "fr3": "FR3"}[arm]
            if col == 0:
                ax.set_title(f"{name}, from above: objects on the table (z = 0)")
                ax.set_xlabel("x (m, forward)"), ax.set_ylabel("y (m, left)")
                if arm == "iiwa":
                    for obj in kitchen().objects:
                        ax.plot(obj.position[0], obj.position[1], "o", color=colours[obj.category], mec="k")
                        ax.annotate(obj.name, obj.position[:2], fontsize=7, xytext=(3, 3), textcoords="offset points")
            else:
                ax.set_title(f"{name}, from the side: objects straight in front")
                ax.set_xlabel("distance from the base axis (m)"), ax.set_ylabel("object height z (m)")
                ax.axhline(0.0, color="0.5", lw=0.8)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[c], alpha=0.6) for c in ("A", "B", "C")]
    fig.legend(handles, [labels[c] for c in ("A", "B", "C")], loc="lower center", ncol=3)
    fig.suptitle("Where an object lets the arm do every action its category allows (hand down; tilt 20°)")
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out} in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
