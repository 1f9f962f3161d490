"""`nudgebot demo`: the main job. ``--task`` runs any task file (docs/tasks.md); ``--compare-memory`` runs
it with memory off and with the hint, side by side."""

from __future__ import annotations

import sys

from nudgebot.commands.ask_flags import add_ask_flags, ask_config
from nudgebot.commands.exit_codes import INTERRUPTED, NOTHING_DONE, OK
from nudgebot.commands.ranking_flags import add_ranking_flags, ranking_options
from nudgebot.errors import NudgebotError


def _demo(args) -> int:
    from nudgebot.experiments.demo import run_demo
    from nudgebot.task.task_file import resolve_task
    from nudgebot.task.task_reach import check_task_reach

    task = check_task_reach(resolve_task(args.task), where=args.task)  # before the model loads
    if args.compare_memory and args.record is not None:
        raise NudgebotError("--record: not with --compare-memory; record one memory mode's demo at a time")
    if args.compare_memory and args.memory is not None:
        raise NudgebotError(f"--memory {args.memory}: not with --compare-memory, which runs memory off and hint")

    options = ranking_options(args)
    ask = ask_config(args)
    if args.backend == "scripted":
        if not args.reply:
            raise NudgebotError("--backend scripted needs at least one --reply '# Verb ; item &'")
        options = {"replies": args.reply, "repeat_last": args.repeat_last}
    elif args.backend == "openai":
        from nudgebot.planner.backends.options import check_timeout_s

        options = {k: v for k, v in (("model", args.model), ("base_url", args.base_url)) if v}
        options["timeout_s"] = check_timeout_s(args.timeout, "--timeout")
        options["max_tokens"] = args.max_tokens
    elif args.backend == "local" and args.model:
        options["model_path"] = args.model
    if args.threads is not None:
        if args.backend != "local" or args.threads < 1:
            raise NudgebotError(f"--threads: expected an integer >= 1 with --backend local, got {args.threads}")
        options["n_threads"] = args.threads
    common = dict(episodes=args.episodes, backend_name=args.backend, steps=args.steps, seed=args.seed,
                  episode_time_s=args.episode_time, backend_options=options, plots=not args.no_plots, task=task,
                  ask=ask)
    try:
        if args.compare_memory:
            from nudgebot.experiments.compare_memory import run_compare_memory

            comparison = run_compare_memory(args.out, **common)
        else:
            summary = run_demo(args.out, memory=args.memory or "hint", record=args.record, **common)
    except KeyboardInterrupt:
        print(f"nudgebot: interrupted; the history and a partial report are in {args.out}", file=sys.stderr)
        return INTERRUPTED
    if args.compare_memory:
        for row in comparison["rows"]:
            print(f"memory {row['memory']}: corrections per episode {row['corrections_per_episode']}, steps done "
                  f"{row['steps_done_per_episode']}, right unaided {row['unaided_share_per_episode']}, "
                  f"right at first proposal {row['first_proposal_share_per_episode']}")
        print(f"Report: {args.out}/report.md")
        if not any(any(row["completed_per_episode"]) for row in comparison["rows"]):
            print("nudgebot: no episode completed the task, with memory off or hint; see the report for why",
                  file=sys.stderr)
            return NOTHING_DONE
        return OK
    counts = summary["corrections_per_episode"]
    done = sum(e["completed"] for e in summary["episodes"])
    print(f"{done}/{len(counts)} episode(s) completed the task; corrections per episode: {counts}; "
          f"{summary['wall_time_s']:.1f} s. Report: {args.out}/report.md")
    if not done:
        print(f"nudgebot: {nothing_done(summary['episodes'])}", file=sys.stderr)
        return NOTHING_DONE
    return OK


def nothing_done(episodes: list[dict]) -> str:
    """Why a demo completed no episode, in one line: each episode's end (the planner's error among them)."""
    why = "; ".join(f"episode {e['episode']}: {' '.join(str(e['ended_because']).split())}"
                    for e in episodes) or "no episode ran"
    if not any(e["actions"] for e in episodes):
        return f"the planner never produced a usable action ({why})"
    return f"no episode completed the task ({why})"


def register(subparsers) -> None:
    from nudgebot.planner.backends import BACKEND_NAMES

    parser = subparsers.add_parser("demo", help="a task (the cooking task by default) end to end, learning "
                                               "across episodes")
    parser.add_argument("--task", default="cooking_beans",
                        help="a task file (.toml, docs/tasks.md) or a built-in task's name (default: cooking_beans)")
    parser.add_argument("--compare-memory", action="store_true",
                        help="run the task with memory off and with memory hint into OUT/memory-off and "
                             "OUT/memory-hint, and compare them in OUT/report.md")
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--backend", choices=sorted(BACKEND_NAMES), default="local")
    parser.add_argument("--memory", choices=["off", "hint", "override"], default=None,
                        help="correction memory (default hint)")
    parser.add_argument("--out", default="demo-out", help="folder for the report (default: demo-out)")
    parser.add_argument("--steps", type=int, default=None, help="only the first N steps of the task")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episode-time", type=float, default=600.0,
                        help="sim seconds an episode may take, the planner's thinking included (default 600)")
    parser.add_argument("--model", default=None, help="model name (openai) or GGUF path (local)")
    parser.add_argument("--base-url", default=None, help="OpenAI-compatible server URL (openai backend)")
    parser.add_argument("--timeout", type=float, default=120.0,
                        help="seconds a decision may take, the client's retries included (openai backend; a CPU "
                             "server needs more than a cloud one)")
    parser.add_argument("--max-tokens", type=int, default=200,
                        help="reply length bound (openai backend); a reasoning cut off here is followed by "
                             "a request for the action alone")
    add_ranking_flags(parser)
    parser.add_argument("--threads", type=int, default=None,
                        help="local backend: CPU threads of the model (default 2; 1 when several runs share the cores)")
    add_ask_flags(parser)
    parser.add_argument("--reply", action="append", default=[], help="scripted backend: a reply (repeatable)")
    parser.add_argument("--repeat-last", action="store_true", help="scripted backend: repeat the last reply")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--record", default=None, metavar="FILE.rrd",
                        help="also record every episode for Rerun (needs the rerun extra): rerun FILE.rrd")
    parser.set_defaults(func=_demo)
