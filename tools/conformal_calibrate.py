"""Calibrate the conformal prediction sets of asking by waiting (docs/asking.md), and measure them.

Calibration runs on a development set: generated tasks of another seed than the reported ones (default
1000; the reported generated tasks are seed 0). Each task's steps are scored by the embedded model
teacher-forced (``nudgebot.experiments.teacher_forced``): episode 1 without a hint, episode 2 with the
memory hint. Each row keeps every valid reply's score, so q̂ at any ε is recomputed from saved rows.

    python tools/conformal_calibrate.py --tasks 21 --out runs/conformal-dev       # the model, ~30 min
    python tools/conformal_calibrate.py --from docs/conformal/calibration.jsonl    # the tables, seconds
    python tools/conformal_calibrate.py --from docs/conformal/calibration.jsonl --write-package
    python tools/conformal_calibrate.py --reported --out runs/conformal-reported   # the reported trials
    python tools/conformal_calibrate.py --from docs/conformal/calibration.jsonl \
        --evaluate docs/conformal/reported.jsonl                                   # coverage there

``--write-package`` writes the rows' nonconformity scores to the package's
``nudgebot/planner/conformal_calibration.json``, which ``--ask`` reads.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from nudgebot.experiments.task_gen import generate_task
from nudgebot.experiments.teacher_forced import score_task
from nudgebot.planner.conformal import PROMPT_KINDS, nonconformity, prediction_set, quantile, softmax
from nudgebot.task.task_file import builtin_tasks, load_task

EPSILONS = (0.05, 0.1, 0.15, 0.2, 0.3)
REPORTED_SEED, REPORTED_GENERATED = 0, 20
PACKAGE_FILE = Path(__file__).resolve().parents[1] / "src/nudgebot/planner/conformal_calibration.json"


def kind(row: dict) -> str:
    return "hinted" if row["hinted"] else "plain"


def usable(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("scores") and r["wanted"] in r["scores"]]


def nonconformities(rows: list[dict]) -> dict[str, list[float]]:
    return {k: [nonconformity(softmax(r["scores"]), r["wanted"]) for r in usable(rows) if kind(r) == k]
            for k in PROMPT_KINDS}


def evaluate(calibration: list[dict], rows: list[dict], epsilon: float, pooled: bool = False) -> dict:
    """Coverage, asking rate and mean set size of ``rows`` with q̂ from ``calibration`` at ``epsilon``
    (per kind of prompt, or ``pooled`` over both)."""
    scores = nonconformities(calibration)
    q = {k: quantile(scores[k] if not pooled else scores["plain"] + scores["hinted"], epsilon)
         for k in PROMPT_KINDS}
    out = {}
    for k in (*PROMPT_KINDS, "all"):
        chosen = [r for r in usable(rows) if k == "all" or kind(r) == k]
        sets = [prediction_set(softmax(r["scores"]), q[kind(r)]) for r in chosen]
        covered = [r["wanted"] in s for r, s in zip(chosen, sets)]
        top = [max(r["scores"], key=r["scores"].get) == r["wanted"] for r in chosen]
        out[k] = {"rows": len(chosen), "coverage": float(np.mean(covered)) if chosen else None,
                  "asking_rate": float(np.mean([len(s) > 1 for s in sets])) if chosen else None,
                  "mean_set": float(np.mean([len(s) for s in sets])) if chosen else None,
                  "top1": float(np.mean(top)) if chosen else None,
                  "options": float(np.mean([len(r["scores"]) for r in chosen])) if chosen else None}
    out["q_hat"] = q
    return out


def print_table(calibration: list[dict], rows: list[dict], label: str, epsilons=EPSILONS, stream=sys.stdout) -> None:
    stream.write(f"\n{label}\n  ε     kind    rows  q̂      coverage  asking  mean set  top-1  options\n")
    for eps in epsilons:
        result = evaluate(calibration, rows, eps)
        for k in (*PROMPT_KINDS, "all"):
            r = result[k]
            if not r["rows"]:
                continue
            q = f"{result['q_hat'][k]:.4f}" if k in PROMPT_KINDS else "  -   "
            stream.write(f"  {eps:<5} {k:<7} {r['rows']:>4}  {q}  {r['coverage']:7.1%}  {r['asking_rate']:6.1%}"
                         f"  {r['mean_set']:8.2f}  {r['top1']:5.1%}  {r['options']:6.1f}\n")


def reported_tasks() -> list:
    examples = sorted((Path(__file__).resolve().parents[1] / "examples/tasks").glob("*.toml"))
    return ([load_task(builtin_tasks()["cooking_beans"])] + [load_task(p) for p in examples]
            + [generate_task(REPORTED_SEED, i) for i in range(REPORTED_GENERATED)])


def run(tasks: list, out: Path, threads: int, seed: int, name: str) -> list[dict]:
    from nudgebot.planner.backends.local import LocalBackend

    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    backend = LocalBackend(n_threads=threads)
    rng = np.random.default_rng(seed)   # which hinted prompts state an accepted action, which a correction
    try:
        with (out / name).open("w", encoding="utf-8") as log:
            for i, task in enumerate(tasks):
                def on_row(row: dict) -> None:
                    rows.append(row)
                    log.write(json.dumps(row) + "\n")
                    log.flush()
                score_task(backend, task, rng, on_row)
                sys.stderr.write(f"conformal: {i + 1}/{len(tasks)} {task.name}: {len(rows)} rows\n")
    finally:
        backend.close()
    return rows


def read_rows(paths: list[Path]) -> list[dict]:
    return [json.loads(line) for p in paths for line in p.read_text(encoding="utf-8").splitlines() if line.strip()]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/conformal-dev"))
    parser.add_argument("--seed", type=int, default=1000, help="development seed (the reported tasks use 0)")
    parser.add_argument("--tasks", type=int, default=21, help="development tasks (docs/asking.md: 21)")
    parser.add_argument("--first", type=int, default=0, help="first development task index")
    parser.add_argument("--threads", type=int, default=1, help="llama.cpp threads")
    parser.add_argument("--from", dest="source", type=Path, nargs="+", help="calibration rows (jsonl)")
    parser.add_argument("--evaluate", type=Path, nargs="+", help="with --from: rows to measure coverage on")
    parser.add_argument("--reported", action="store_true", help="score the reported tasks (no calibration)")
    parser.add_argument("--epsilon", type=float, nargs="+", default=list(EPSILONS))
    parser.add_argument("--write-package", action="store_true",
                        help="with --from: write the package's calibration file from the rows")
    parser.add_argument("--json", action="store_true", help="with --evaluate: print the results as JSON")
    args = parser.parse_args()
    if args.reported:
        if args.seed == REPORTED_SEED:
            raise SystemExit("--reported scores seed 0's tasks; calibration must use another seed")
        run(reported_tasks(), args.out, args.threads, args.seed, "reported.jsonl")
        return 0
    if args.source:
        rows = read_rows(args.source)
    else:
        if args.seed == REPORTED_SEED:
            raise SystemExit("seed 0's generated tasks are reported: calibrate on another --seed")
        tasks = [generate_task(args.seed, args.first + i) for i in range(args.tasks)]
        rows = run(tasks, args.out, args.threads, args.seed, "calibration.jsonl")
    print_table(rows, rows, f"calibration rows on themselves ({len(usable(rows))} rows)", args.epsilon)
    if args.evaluate:
        evaluated = read_rows(args.evaluate)
        print_table(rows, evaluated, f"evaluated: {', '.join(map(str, args.evaluate))}", args.epsilon)
        if args.json:
            print(json.dumps({str(e): evaluate(rows, evaluated, e) for e in args.epsilon}))
    if args.write_package:
        scores = nonconformities(rows)
        PACKAGE_FILE.write_text(json.dumps({
            "source": "tools/conformal_calibrate.py: teacher-forced generated tasks of a development seed",
            "tasks": sorted({r["task"] for r in rows}),
            "nonconformity": {k: [round(v, 6) for v in scores[k]] for k in PROMPT_KINDS}}, indent=1) + "\n")
        print(f"wrote {PACKAGE_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
