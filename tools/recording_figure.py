"""A figure from a Rerun recording, read back with Rerun's SDK (the README's docs/recording.png).

    nudgebot run push_to_stove --out /tmp/run --record /tmp/x.rrd
    python tools/recording_figure.py /tmp/x.rrd [--out docs/recording.png]

From above: the objects, the arm's links (its bodies' recorded poses) at three moments, the hand's path
and the belief's particles then; over time: confidence, damping, resample rate and force, the mass per
object, and the events. Rerun's own viewer needs a GPU context this machine's headless setup lacks.
"""

from __future__ import annotations

import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nudgebot.record.rerun_read import recorded_columns  # noqa: E402

SHOWN_EVENTS = ("action_started", "push_started", "correction_detected", "action_completed")
CATEGORY_COLOR = {(217, 140, 51): "#d98c33", (89, 115, 191): "#5973bf", (77, 191, 77): "#4dbf4d"}


def series(columns: dict, entity: str) -> tuple[np.ndarray, np.ndarray]:
    data = columns[entity]
    return np.array(data["sim_time"]), np.array([v[0] for v in data["Scalars:scalars"]])


def nearest(times: list[float], t: float) -> int:
    return int(np.argmin(np.abs(np.array(times) - t)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording")
    parser.add_argument("--out", default="docs/recording.png")
    args = parser.parse_args(argv)
    columns = recorded_columns(args.recording)
    events = columns["/events"]
    texts = [row[0] for row in events["TextLog:text"]]
    marks = [(t, text.split(" ", 1)[0]) for t, text in zip(events["sim_time"], texts)
             if text.split(" ", 1)[0] in SHOWN_EVENTS]
    bodies = sorted(e for e in columns if e.startswith("/world/arm/") and "/geom" not in e and e != "/world/arm/world")
    samples = columns[bodies[0]]["sim_time"]
    t_end = samples[-1]
    pushes = [t for t, kind in marks if kind == "push_started"]
    detected = [t for t, kind in marks if kind == "correction_detected"]
    moments = [samples[0] + 0.5, (pushes[0] + 0.5) if pushes else t_end / 2, detected[0] if detected else t_end]

    fig = plt.figure(figsize=(13, 6.2))
    top = fig.add_axes([0.04, 0.08, 0.40, 0.86])
    scal = fig.add_axes([0.52, 0.56, 0.45, 0.38])
    mass_ax = fig.add_axes([0.52, 0.08, 0.45, 0.38], sharex=scal)

    objects = columns["/world/objects"]
    for position, label, color in zip(objects["Points3D:positions"][0], objects["Points3D:labels"][0],
                                      objects["Points3D:colors"][0]):
        rgb = tuple((int(color) >> s) & 255 for s in (24, 16, 8))
        top.scatter(position[0], position[1], s=160, color=CATEGORY_COLOR.get(rgb, "grey"), alpha=0.7, zorder=2)
        top.annotate(label, (position[0], position[1]), textcoords="offset points", xytext=(7, -3), fontsize=8)
    _, ee_x = series(columns, "/scalars/ee_x_m")
    _, ee_y = series(columns, "/scalars/ee_y_m")
    top.plot(ee_x, ee_y, color="#ff5a1f", lw=1.5, label="hand path (trace, 50 Hz)", zorder=3)
    particles = columns["/world/belief/particles"]
    shades = ("#c9b6f2", "#9f7ee8", "#6a3fd6")
    for moment, shade in zip(moments, shades):
        i = nearest(samples, moment)
        links = np.array([columns[b]["Transform3D:translation"][i][0] for b in bodies])
        top.plot(links[:, 0], links[:, 1], "-o", color="#3b4556", alpha=0.35 + 0.2 * shades.index(shade), ms=3, lw=3,
                 zorder=4)
        j = nearest(particles["sim_time"], moment)
        cloud = np.array(particles["Points3D:positions"][j])
        top.scatter(cloud[:, 0], cloud[:, 1], s=4, color=shade, zorder=5, label=f"particles, arm at t = {moment:.1f} s")
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("from above: arm (recorded body poses), hand path, belief", fontsize=10)
    top.legend(fontsize=7, loc="lower left")
    top.grid(alpha=0.3)

    for entity, scale, label, color in (("/scalars/confidence", 1, "confidence c", "#7a3fe0"),
                                        ("/scalars/damping_ns_m", 85, "damping / 85 N·s/m", "#159a9c"),
                                        ("/scalars/resample_rate", 1, "resample rate", "#f0a020"),
                                        ("/scalars/force_n", 20, "force / 20 N", "#e0245e")):
        t, v = series(columns, entity)
        scal.plot(t, v / scale, label=label, color=color, lw=1.4)
    scal.set_ylim(-0.05, 1.1)
    scal.legend(fontsize=7, loc="lower right", ncol=2)
    scal.set_title("scalars (the trace, 50 Hz) and events (text log)", fontsize=10)
    for t, kind in marks:
        for ax in (scal, mass_ax):
            ax.axvline(t, color="grey", lw=0.7, ls="--")
        scal.annotate(kind.replace("_", " "), (t, 1.1), rotation=90, fontsize=7, va="top", ha="right", color="grey")
    for entity in sorted(e for e in columns if e.startswith("/mass/")):
        t, v = series(columns, entity)
        if v.max() > 0.05:
            mass_ax.plot(t, v, label=entity[len("/mass/"):].replace("\\ ", " "), lw=1.4)
    mass_ax.set_ylabel("posterior mass")
    mass_ax.set_xlabel("sim time (s)")
    mass_ax.legend(fontsize=7, loc="center right")
    mass_ax.set_title("belief: mass per object (~20 Hz samples)", fontsize=10)
    fig.savefig(args.out, dpi=110)
    print(f"{args.out}: {len(samples)} pose samples over {t_end:.1f} s, {len(texts)} events, "
          f"{len(columns['/scalars/confidence']['sim_time'])} trace rows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
