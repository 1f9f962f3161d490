"""Run sweep cases on Ray (a local instance, or an existing cluster) or in a plain serial loop.

Each task gets only ``(seed, case id)``: the worker generates the case and runs it
(:func:`nudgebot.experiments.sweep.episode.run_case_id`), so case generation runs in parallel too and
a result always names its case. A case that raises is an error row made in the worker; a worker that
dies (a crash of the process, not an exception) is an error row made here with Ray's message. Tasks
are not retried: a case that crashes once would crash again, being deterministic.

At most ``2 × workers`` tasks are in flight, so Ctrl-C has little to cancel; on Ctrl-C (or any other
exception in the driver) the tasks in flight are cancelled, a Ray instance started here is shut down,
and the exception goes on to the caller, which keeps the rows already delivered.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable, Iterable

from nudgebot._checks import check_positive
from nudgebot.errors import NudgebotError
from nudgebot.experiments.sweep.episode import error_row, run_case_id

Episode = Callable[[int, str], dict]      # (sweep seed, case id) -> row
OnRow = Callable[[dict], None]


@dataclass(frozen=True)
class EngineConfig:
    """serial: run in this process, one case after the other, without Ray; workers: Ray's CPUs for a
    local instance (each case takes one), or how many cases to keep running on a cluster (None: the
    cluster's CPU count); address: an existing cluster (Ray's forms: ``auto``, ``HOST:PORT``,
    ``ray://HOST:PORT``), None for a new local instance; object_store_mb: a local instance's object
    store, MB (rows are small)."""

    serial: bool = False
    workers: int | None = None
    address: str | None = None
    object_store_mb: int = 128

    def __post_init__(self) -> None:
        if self.workers is not None:
            if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
                raise NudgebotError(f"--workers: expected an integer >= 1, got {self.workers!r}")
        check_positive("EngineConfig", object_store_mb=self.object_store_mb)
        if self.serial and self.address is not None:
            raise NudgebotError("--serial runs in this process: expected no --address with it")


@dataclass
class EngineInfo:
    """How a run went: the engine ("ray" or "serial"), its workers, the cluster's address (None for a
    local instance), and the seconds spent starting it."""

    engine: str
    workers: int
    address: str | None = None
    startup_s: float = 0.0


def run_serial(seed: int, case_ids: Iterable[str], on_row: OnRow, episode: Episode = run_case_id) -> EngineInfo:
    """Each case in this process, in order."""
    for text in case_ids:
        on_row(_guarded(episode, seed, text))
    return EngineInfo("serial", 1)


def _guarded(episode: Episode, seed: int, text: str) -> dict:
    try:
        return episode(seed, text)
    except Exception as error:  # an episode function that raised itself: still only that case's row
        from nudgebot.experiments.sweep.episode import describe

        return error_row(seed, text, describe(error))


def _start_ray(config: EngineConfig, started: list[bool]) -> tuple[int, str | None]:
    import ray

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # nothing leaves the machine
    if ray.is_initialized():  # the caller's own instance or cluster
        return config.workers or max(1, int(ray.cluster_resources().get("CPU", 1))), None
    if config.address is None:
        workers = config.workers or (os.cpu_count() or 1)
        # "local": a new instance even if another one runs on this machine (RAY_ADDRESS, `ray start`)
        ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 object_store_memory=config.object_store_mb * 1024 * 1024, logging_level="warning")
        started.append(True)
        return workers, None
    try:
        ray.init(address=config.address, log_to_driver=False, logging_level="warning")
    except (ConnectionError, ValueError, RuntimeError) as error:
        raise NudgebotError(f"--address {config.address}: cannot connect to a Ray cluster there "
                            f"({' '.join(str(error).split())[:200]}); expected the address "
                            "`ray start --head` printed, or auto") from None
    started.append(True)
    return config.workers or max(1, int(ray.cluster_resources().get("CPU", 1))), config.address


def _crash_message(error: BaseException) -> str:
    """One line of a Ray failure: the task's own exception if it raised one, else Ray's first line."""
    cause = getattr(error, "cause", None)
    if isinstance(cause, BaseException):
        from nudgebot.experiments.sweep.episode import describe

        return describe(cause)
    first = next((line.strip() for line in str(error).splitlines() if line.strip()), "")
    return f"{type(error).__name__}: {first or 'no message'}"


def run_ray(seed: int, case_ids: Iterable[str], on_row: OnRow, config: EngineConfig = EngineConfig(),
            episode: Episode = run_case_id) -> EngineInfo:
    """The cases as Ray tasks of one CPU each; ``on_row`` gets each row as it arrives (any order)."""
    import ray

    begin = time.perf_counter()
    started: list[bool] = []
    workers, address = _start_ray(config, started)
    info = EngineInfo("ray", workers, address, round(time.perf_counter() - begin, 3))
    task = ray.remote(num_cpus=1, max_retries=0)(episode)
    pending: dict = {}  # ObjectRef -> case id
    todo = iter(case_ids)
    try:
        while True:
            while len(pending) < 2 * workers:
                text = next(todo, None)
                if text is None:
                    break
                pending[task.remote(seed, text)] = text
            if not pending:
                break
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                text = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayError as error:
                    row = error_row(seed, text, _crash_message(error))
                on_row(row)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
    return info


def run_cases(seed: int, case_ids: Iterable[str], on_row: OnRow, config: EngineConfig = EngineConfig(),
              episode: Episode = run_case_id) -> EngineInfo:
    """Run every case, serially or on Ray per ``config``; see :func:`run_serial`, :func:`run_ray`."""
    if config.serial:
        return run_serial(seed, case_ids, on_row, episode)
    return run_ray(seed, case_ids, on_row, config, episode)
