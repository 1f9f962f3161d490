"""`nudgebot eval recall`: the paper's text experiment (Table 1) from the command line.

Writes ``DIR/recall.json``, ``DIR/recall.png`` and, trial by trial as they finish,
``DIR/trials.jsonl``, and prints a table like the
paper's. Several memory modes (``--memory hint off``) run on the same trials,
each trial under every mode in turn (a backend that reuses its prompt prefix
evaluates each history once); they write ``DIR/recall_<mode>.json`` each and one
chart. With ``--json`` the JSON goes to stdout (one object per mode, one per
line) and the table to stderr, so the output pipes into other tools. Progress
goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from nudgebot.commands.ranking_flags import add_ranking_flags, ranking_options
from nudgebot.errors import NudgebotError
from nudgebot.experiments.recall import RecallConfig, RecallResult, run_recall_modes
from nudgebot.planner.backends import BACKEND_NAMES, create
from nudgebot.planner.planner import MEMORY_MODES


def eval_subparsers(subparsers: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """The ``eval`` command's own subparsers, creating ``eval`` if no other module has yet.

    Several experiment modules register under ``nudgebot eval``; argparse refuses a
    second ``add_parser("eval")``, so they share this one.
    """
    parser = subparsers.choices.get("eval")
    if parser is None:
        parser = subparsers.add_parser("eval", help="run the paper's experiments",
                                       description="Run one of the paper's experiments.")
        parser.set_defaults(func=lambda args: (parser.print_help(), 2)[1])
        return parser.add_subparsers(dest="experiment", metavar="EXPERIMENT")
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return parser.add_subparsers(dest="experiment", metavar="EXPERIMENT")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = eval_subparsers(subparsers).add_parser(
        "recall", help="does the planner recall a correction n interactions later? (paper, Table 1)",
        description="The paper's text experiment: generated histories in which the human corrected the "
                    "planner n interactions ago; success = the corrected action is chosen when the same "
                    "situation comes back.")
    parser.add_argument("--backend", choices=BACKEND_NAMES, default="local", help="planner backend (default: local)")
    parser.add_argument("--memory", choices=MEMORY_MODES, nargs="+", default=["off"], metavar="MODE",
                        help="correction memory: off = the paper (history only), hint, override; "
                             "several run on the same trials (default: off)")
    parser.add_argument("--trials", type=int, default=20, help="trials per n (default: 20)")
    parser.add_argument("--n", type=int, nargs="+", default=[0, 5, 10, 15], metavar="N",
                        help="correction distances in interactions (default: 0 5 10 15)")
    parser.add_argument("--control", action="store_true",
                        help="also run each history without the correction (the model's bias rate)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the history generator (default: 0)")
    parser.add_argument("--json", action="store_true", help="print the JSON result to stdout (table to stderr)")
    parser.add_argument("--out", type=Path, default=Path("runs/recall"), metavar="DIR",
                        help="output directory for recall.json and recall.png (default: runs/recall)")
    parser.add_argument("--model", help="local: path to a GGUF model; openai: the model name")
    parser.add_argument("--n-ctx", type=int, default=None, metavar="TOKENS",
                        help="local: context length (long histories need more than the default 4096)")
    add_ranking_flags(parser)
    parser.add_argument("--base-url", help="openai: server root, e.g. http://127.0.0.1:8080/v1")
    parser.add_argument("--reply", action="append", default=None, metavar="TEXT",
                        help="scripted: a reply to give (repeatable; the last one repeats)")
    parser.add_argument("--max-retries", type=int, default=2, help="follow-ups after a rejected reply (default: 2)")
    parser.set_defaults(func=run)


def backend_options(args: argparse.Namespace) -> dict[str, Any]:
    """The ``create`` options for the chosen backend from the command-line flags."""
    options = ranking_options(args)   # raises first if they are given for another backend
    if args.backend == "scripted":
        if not args.reply:
            raise NudgebotError("--backend scripted needs at least one --reply TEXT, e.g. --reply '# Place ; on the stove &'")
        return {"replies": args.reply, "repeat_last": True}
    if args.reply:
        raise NudgebotError(f"--reply is only for --backend scripted, not {args.backend}")
    if args.model:
        options["model_path" if args.backend == "local" else "model"] = args.model
    if args.n_ctx is not None:
        if args.backend != "local":
            raise NudgebotError(f"--n-ctx is only for --backend local, not {args.backend}")
        options["n_ctx"] = args.n_ctx
    if args.base_url:
        if args.backend != "openai":
            raise NudgebotError(f"--base-url is only for --backend openai, not {args.backend}")
        options["base_url"] = args.base_url
    return options


def format_table(result: RecallResult) -> str:
    """The paper's Table 1 layout: one column per n, rows of rates in percent."""
    rows = [("Correction n steps ago", [str(n) for n in result.ns]),
            ("Success rate", [f"{r:.0%}" for r in result.success_rate])]
    if result.control_rate is not None:
        rows.append(("Control (no correction)", [f"{r:.0%}" for r in result.control_rate]))
    if any(result.no_action_rate):
        rows.append(("No valid action", [f"{r:.0%}" for r in result.no_action_rate]))
    label_width = max(len(label) for label, _ in rows)
    width = max(len(cell) for _, cells in rows for cell in cells)
    lines = [f"{label:<{label_width}}  " + "  ".join(f"{cell:>{width}}" for cell in cells) for label, cells in rows]
    title = (f"Recall of corrections: backend {result.backend}, memory {result.memory}, "
             f"{result.trials} trials per n")
    return "\n".join([title, *lines])


def plot_recall(results: list[RecallResult], path: Path) -> None:
    """A grouped bar chart of success rate per n for each memory mode (and the control rate)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as error:
        raise NudgebotError(f"plotting needs matplotlib ({error}); pip install matplotlib") from None
    result = results[0]
    x = np.arange(len(result.ns))
    series = [(f"success, memory {r.memory}", r.success_rate) for r in results]
    if result.control_rate is not None:
        series.append(("control (no correction)", result.control_rate))
    width = 0.8 / len(series)
    figure, axes = plt.subplots(figsize=(5.5, 3.8), dpi=120)
    for k, (label, rates) in enumerate(series):
        bars = axes.bar(x + (k - (len(series) - 1) / 2) * width, np.asarray(rates) * 100, width, label=label)
        axes.bar_label(bars, fmt="%.0f%%", fontsize=8)
    axes.set_xticks(x, [str(n) for n in result.ns])
    axes.set_xlabel("correction n interactions ago")
    axes.set_ylabel("rate (%)")
    axes.set_ylim(0, 110)
    axes.set_title(f"Recall of corrections ({result.backend}, {result.trials} trials per n)", fontsize=9)
    # Below the axes: bars may reach 100 % anywhere, so no corner inside is free.
    axes.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=min(len(series), 2),
                frameon=False)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def run(args: argparse.Namespace) -> int:
    modes = tuple(dict.fromkeys(args.memory))
    config = RecallConfig(ns=tuple(args.n), trials=args.trials, memory_mode=modes[0], control=args.control,
                          max_retries=args.max_retries)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise NudgebotError(f"--out {args.out}: cannot create the directory: {error.strerror}") from None
    backend = create(args.backend, **backend_options(args))

    tally: dict[tuple[int, str], list[bool]] = {}

    def progress(i: int, k: int, n: int, control: bool) -> None:
        so_far = ", ".join(f"{mode} {sum(hits)}/{len(hits)}" for (m, mode), hits in tally.items() if m == n)
        print(f"recall: n={n} trial {i}/{k}{' (control)' if control else ''}" + (f"  [{so_far}]" if so_far else ""),
              file=sys.stderr, flush=True)

    trials_path = args.out / "trials.jsonl"
    with trials_path.open("w", encoding="utf-8") as log:
        def on_result(mode: str, result: dict) -> None:   # kept as it comes: a stopped run keeps its trials
            tally.setdefault((result["n"], mode), []).append(bool(result["success"]))
            log.write(json.dumps({"mode": mode, **result}) + "\n")
            log.flush()

        try:
            results = run_recall_modes(backend, config, modes, np.random.default_rng(args.seed), progress=progress,
                                       seed=args.seed, on_result=on_result)
        finally:
            backend.close()
    paths = []
    for result in results:
        path = args.out / ("recall.json" if len(results) == 1 else f"recall_{result.memory}.json")
        path.write_text(json.dumps(result.to_json(), indent=2) + "\n", encoding="utf-8")
        paths.append(path)
    plot_recall(results, args.out / "recall.png")
    table = "\n\n".join(format_table(result) for result in results)
    if args.json:
        print(table, file=sys.stderr)
        for result in results:
            print(json.dumps(result.to_json()))
    else:
        print(table)
        print(f"wrote {', '.join(map(str, paths))} and {args.out / 'recall.png'}")
    return 0
