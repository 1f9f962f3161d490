"""`nudgebot tasks`: named and generated tasks, two episodes each, memory off beside memory hint."""

from __future__ import annotations

import sys

from nudgebot.commands.ask_flags import add_ask_flags, ask_config
from nudgebot.commands.exit_codes import INTERRUPTED, OK
from nudgebot.errors import NudgebotError


def _tasks(args) -> int:
    from nudgebot.experiments.task_gen import generate_tasks
    from nudgebot.experiments.two_episodes import run_tasks
    from nudgebot.task.task_file import resolve_task
    from nudgebot.task.task_reach import check_task_reach

    if args.generated < 0:
        raise NudgebotError(f"--generated: expected an integer >= 0, got {args.generated}")
    if args.first < 0:
        raise NudgebotError(f"--first: expected an integer >= 0, got {args.first}")
    ask = ask_config(args)
    tasks = [check_task_reach(resolve_task(name), where=name) for name in args.task]  # before the model loads
    if args.generated:
        tasks += generate_tasks(args.seed, args.generated, first=args.first)
    if not tasks:
        raise NudgebotError("expected --task FILE|NAME (repeatable) and/or --generated N")
    options = {"model_path": args.model} if args.backend == "local" and args.model else {}
    if args.threads is not None:
        if args.backend != "local" or args.threads < 1:
            raise NudgebotError(f"--threads: expected an integer >= 1 with --backend local, got {args.threads}")
        options["n_threads"] = args.threads
    if args.backend == "scripted":
        if not args.reply:
            raise NudgebotError("--backend scripted needs at least one --reply '# Verb ; item &'")
        options = {"replies": args.reply, "repeat_last": True}
    try:
        summary = run_tasks(args.out, tasks, episodes=args.episodes, backend_name=args.backend, seed=args.session_seed,
                            episode_time_s=args.episode_time, backend_options=options, plots=False, ask=ask)
    except KeyboardInterrupt:
        print(f"nudgebot: interrupted; the tasks that finished are in {args.out}/results.jsonl", file=sys.stderr)
        return INTERRUPTED
    for mode, clean in summary["clean_last_episode"].items():
        print(f"memory {mode}: {clean['clean']} of {clean['tasks']} tasks completed the last episode with no "
              f"correction")
    print(f"Report: {args.out}/report.md")
    return OK


def register(subparsers) -> None:
    parser = subparsers.add_parser("tasks", help="tasks (named and generated) for two episodes each, memory off "
                                                "beside memory hint")
    parser.add_argument("--task", action="append", default=[],
                        help="a task file (.toml) or a built-in task's name (repeatable)")
    parser.add_argument("--generated", type=int, default=0, help="this many generated tasks (default 0)")
    parser.add_argument("--seed", type=int, default=0, help="the generated tasks' seed (default 0)")
    parser.add_argument("--first", type=int, default=0, help="index of the first generated task (default 0)")
    parser.add_argument("--session-seed", type=int, default=0, help="the sessions' seed (default 0)")
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--backend", choices=["local", "scripted"], default="local")
    parser.add_argument("--model", default=None, help="GGUF path (local backend)")
    parser.add_argument("--threads", type=int, default=None,
                        help="local backend: CPU threads of the model (default 2; 1 when several runs share the cores)")
    parser.add_argument("--reply", action="append", default=[], help="scripted backend: a reply (repeatable)")
    parser.add_argument("--episode-time", type=float, default=600.0,
                        help="sim seconds an episode may take, the planner's thinking included (default 600)")
    add_ask_flags(parser)
    parser.add_argument("--out", default="tasks-out", help="folder for the report (default: tasks-out)")
    parser.set_defaults(func=_tasks)
