"""Choose the embedded backend's ranking weights (λ, hinted λ) on a development set.

The development set is the recall experiment's generator run from another seed
(default 1000; the reported table uses seed 0), with generated kitchens and
histories. The script checks that none of its histories is one of the reported
ones, runs every trial once through the embedded model (memory hint, memory
off, and the control without the correction) and keeps, per query, each valid
reply's log-probability after the chat and after the content-free prompt. The
ranking under any λ is rebuilt from those two numbers, so one model pass gives
the whole grid:

- hinted λ (prompts that state a remembered correction): the one with the
  highest hint recall;
- λ (every other prompt): the one with the largest recall gain of memory off
  over the control, i.e. how much the correction in the history, not the
  model's prior, moves the choice.

Ties go to the λ with the larger mean margin (the corrected reply's score
minus the best other reply's, over the rows the rate counts), the choice
furthest from flipping. Usage, from the repository root:

    python tools/ranking_dev.py --out runs/ranking-dev
    python tools/ranking_dev.py --from runs/ranking-dev/dev.jsonl   # tables only

``--held-out`` runs the reported trials (seed 0, 20 per n) the same way, and
``--from FILE --at λ λ_hint`` prints a run's rates at given weights (what
``nudgebot eval recall --memory hint off --control`` reports with those weights).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from nudgebot.experiments.recall import RecallConfig, generate_trials, run_recall_modes
from nudgebot.planner.backends.base import Backend, BackendReply, PlannerRequest

GRID = (0.0, 0.25, 0.5, 0.75, 1.0)
HELD_OUT_SEED, HELD_OUT_TRIALS = 0, 20      # `nudgebot eval recall`'s defaults: the reported table


class Recorder(Backend):
    """The embedded backend, keeping the meta of its last reply (the query's scores)."""

    name = "local"

    def __init__(self, inner: Backend) -> None:
        self.inner, self.last_meta, self.last_hinted = inner, None, False

    def complete(self, request: PlannerRequest) -> BackendReply:
        reply = self.inner.complete(request)
        self.last_meta, self.last_hinted = reply.meta, request.hinted
        return reply

    def close(self) -> None:
        self.inner.close()


def history_key(trial, control: bool) -> str:
    return json.dumps([[state.to_dict(), reply] for state, reply in trial.history(control)], sort_keys=True)


def scores(row: dict, weight: float, hint_weight: float) -> dict[str, float]:
    """Each reply's ranking score under λ = ``weight`` (``hint_weight`` for a prompt with a hint)."""
    totals, neutral = row["total_logprob"], row["neutral_logprob"]
    w = hint_weight if row["hinted"] else weight
    return {c: totals[c] - w * neutral[c] for c in totals}


def chosen(row: dict, weight: float, hint_weight: float) -> str:
    """The reply ranked first (see :func:`scores`)."""
    score = scores(row, weight, hint_weight)
    return max(score, key=score.get)


def margin(row: dict, weight: float, hint_weight: float) -> float:
    """The corrected reply's ranking score minus the best other reply's (> 0: it is chosen)."""
    score = scores(row, weight, hint_weight)
    right = row["corrected_reply"]
    return score[right] - max(v for c, v in score.items() if c != right)


def mean_margin(rows: list[dict], mode: str, weight: float, hint_weight: float) -> float:
    return float(np.mean([margin(r, weight, hint_weight) for r in rows if r["mode"] == mode]))


def rates(rows: list[dict], mode: str, weight: float, hint_weight: float, ns: list[int]) -> list[float]:
    out = []
    for n in ns:
        hits = [chosen(r, weight, hint_weight) == r["corrected_reply"]
                for r in rows if r["mode"] == mode and r["n"] == n]
        out.append(float(np.mean(hits)) if hits else float("nan"))
    return out


def tables(rows: list[dict]) -> dict:
    """λ first (memory off and the control carry no hint), then the hinted λ given that λ."""
    ns = sorted({r["n"] for r in rows})
    plain = {w: {mode: rates(rows, mode, w, w, ns) for mode in ("off", "control")} for w in GRID}
    plain_best = max(GRID, key=lambda w: (np.mean(plain[w]["off"]) - np.mean(plain[w]["control"]),
                                          mean_margin(rows, "off", w, w)))
    hint = {w: rates(rows, "hint", plain_best, w, ns) for w in GRID}
    hint_best = max(GRID, key=lambda w: (np.mean(hint[w]), mean_margin(rows, "hint", plain_best, w)))
    hinted = [r["hinted"] for r in rows if r["mode"] == "hint"]
    return {"ns": ns, "trials_per_n": [sum(1 for r in rows if r["mode"] == "off" and r["n"] == n) for n in ns],
            "hinted_share": float(np.mean(hinted)) if hinted else None,
            "grid": {str(w): {"hint": hint[w], **plain[w]} for w in GRID},
            "hint_margin": {str(w): mean_margin(rows, "hint", plain_best, w) for w in GRID},
            "off_margin": {str(w): mean_margin(rows, "off", w, w) for w in GRID},
            "hint_pmi_weight": hint_best, "pmi_weight": plain_best}


def print_tables(result: dict, stream=sys.stdout) -> None:
    ns = result["ns"]
    head = " ".join(f"n={n:<3}" for n in ns)
    for mode, label in (("off", "memory off: recall"), ("control", "control (no correction)"),
                        ("hint", f"memory hint: recall, λ = {result['pmi_weight']}, the rows the hinted λ")):
        trials = "/".join(map(str, result["trials_per_n"]))
        stream.write(f"\n{label} ({trials} trials at n = {'/'.join(map(str, ns))})\n  λ      {head}  mean\n")
        for weight, by_mode in result["grid"].items():
            values = by_mode[mode]
            extra = {"hint": result["hint_margin"], "off": result["off_margin"]}.get(mode)
            stream.write(f"  {float(weight):<5}  " + " ".join(f"{v:5.0%}" for v in values)
                         + f"  {np.mean(values):5.1%}" + (f"  margin {extra[weight]:+.2f}" if extra else "") + "\n")
    stream.write(f"\nchosen: hint_pmi_weight = {result['hint_pmi_weight']}, pmi_weight = {result['pmi_weight']}\n")


def run(out: Path, seed: int, trials: int, ns: tuple[int, ...], held_out: bool = False,
        only: tuple[int, ...] | None = None, threads: int = 2, first_trial: int = 1) -> list[dict]:
    """Run the trials of ``ns`` (only those of ``only``, if given, from trial ``first_trial`` on: the
    same trials, so several processes can share one set) and keep each query's scores in
    ``out/dev.jsonl``."""
    from nudgebot.planner.backends.local import LocalBackend

    config = RecallConfig(ns=ns, trials=trials, control=True)
    dev = generate_trials(config, np.random.default_rng(seed))
    if only:
        config = RecallConfig(ns=only, trials=trials, control=True)
        dev = {n: dev[n] for n in only}
    if first_trial > 1:
        dev = {n: group[first_trial - 1:] for n, group in dev.items()}
        config = RecallConfig(ns=config.ns, trials=trials - first_trial + 1, control=True)
    if not held_out:
        reported = generate_trials(RecallConfig(ns=(0, 5, 10, 15), trials=HELD_OUT_TRIALS),
                                   np.random.default_rng(HELD_OUT_SEED))
        keys = {history_key(t, c) for group in reported.values() for t in group for c in (False, True)}
        shared = sum(history_key(t, c) in keys for group in dev.values() for t in group for c in (False, True))
        if shared:
            raise SystemExit(f"{shared} development histories are also in the reported table; pick another --seed")
    out.mkdir(parents=True, exist_ok=True)
    recorder = Recorder(LocalBackend(n_threads=threads))
    rows: list[dict] = []
    with (out / "dev.jsonl").open("w", encoding="utf-8") as log:
        def on_result(mode: str, result: dict) -> None:
            trial = dev[result["n"]][result["trial"] - 1]
            meta = recorder.last_meta or {}
            number = result["trial"] + first_trial - 1
            row = {"mode": mode, "n": result["n"], "trial": number, "hinted": recorder.last_hinted,
                   "corrected_reply": trial.corrected.reply, "total_logprob": meta.get("total_logprob"),
                   "neutral_logprob": meta.get("neutral_logprob"), "chosen_at_default": result["chosen"]}
            rows.append(row)
            log.write(json.dumps(row) + "\n")
            log.flush()
            sys.stderr.write(f"\rranking-dev: n={result['n']} trial {number}/{trials} {mode:<7}")

        try:
            run_recall_modes(recorder, config, ("hint", "off"), np.random.default_rng(seed), trials=dev,
                             on_result=on_result)
        finally:
            recorder.close()
            sys.stderr.write("\n")
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("runs/ranking-dev"))
    parser.add_argument("--seed", type=int, default=1000, help="development seed (the reported table uses 0)")
    parser.add_argument("--trials", type=int, default=8, help="trials per n")
    parser.add_argument("--n", type=int, nargs="+", default=[0, 5, 10])
    parser.add_argument("--from", dest="source", type=Path, nargs="+",
                        help="recompute the tables from dev.jsonl files (of one set)")
    parser.add_argument("--held-out", action="store_true", help="run the reported trials (seed 0, 20 per n)")
    parser.add_argument("--only-n", type=int, nargs="+", help="run only these n of the set (its other trials skipped)")
    parser.add_argument("--threads", type=int, default=2, help="llama.cpp threads")
    parser.add_argument("--first-trial", type=int, default=1, help="start at this trial of each n (from 1)")
    parser.add_argument("--at", type=float, nargs=2, metavar=("λ", "λ_HINT"),
                        help="with --from: the rates at these weights")
    args = parser.parse_args()
    if args.source:
        rows = [json.loads(line) for source in args.source for line in source.read_text().splitlines()
                if line.strip()]
        out = args.source[0].parent
    elif args.held_out:
        rows = run(args.out, HELD_OUT_SEED, HELD_OUT_TRIALS, (0, 5, 10, 15), held_out=True,
                   only=tuple(args.only_n or ()), threads=args.threads, first_trial=args.first_trial)
        out = args.out
    else:
        rows = run(args.out, args.seed, args.trials, tuple(args.n), only=tuple(args.only_n or ()),
                   threads=args.threads, first_trial=args.first_trial)
        out = args.out
    if args.at:
        ns = sorted({r["n"] for r in rows})
        weight, hint_weight = args.at
        at = {mode: rates(rows, mode, weight, hint_weight, ns) for mode in ("hint", "off", "control")}
        print(f"λ = {weight}, hinted λ = {hint_weight}; n = {ns}")
        for mode, values in at.items():
            print(f"  {mode:<8} " + " ".join(f"{v:5.0%}" for v in values))
        return 0
    result = tables(rows)
    (out / "choice.json").write_text(json.dumps(result, indent=2) + "\n")
    print_tables(result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
