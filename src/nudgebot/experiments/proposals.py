"""What the planner did by itself: its first proposal for each step of a task, before any correction.

Corrections count what the person had to do. This counts what the planner got right on its own: for
each step, the planner's first decision while the person wanted that step (the person's ``progress``
when the decision arrives says which step — the robot holds while the planner thinks, so no step ends
in between), where the decision came from (``llm``: the model; ``memory``: a remembered correction
chosen without the model, override mode), whether its prompt carried a memory hint, and the rank of
the wanted action among the valid replies by the backend's ranking scores (1 = best; None when the
backend reports no scores or did not offer the wanted action). A step is *unaided* when the first
proposal is the wanted action, came from the model and its prompt had no hint.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

from nudgebot.errors import NudgebotError
from nudgebot.task.actions import SemanticAction
from nudgebot.task.task_file import TaskStep

SOURCES = ("llm", "memory")


@dataclass(frozen=True)
class StepProposal:
    """The planner's first proposal for one step. ``proposal`` None: the step was never reached."""

    step: int
    wanted: str
    proposal: str | None = None
    source: str | None = None
    hinted: bool | None = None
    rank: int | None = None
    choices: int | None = None          # how many valid replies the backend ranked

    def __post_init__(self) -> None:
        if isinstance(self.step, bool) or not isinstance(self.step, int) or self.step < 0:
            raise NudgebotError(f"StepProposal.step: expected an integer >= 0, got {self.step!r}")
        if self.source not in (None, *SOURCES):
            raise NudgebotError(f"StepProposal.source: expected one of {list(SOURCES)} or None, got {self.source!r}")
        if self.rank is not None and (self.choices is None or not 1 <= self.rank <= self.choices):
            raise NudgebotError(f"StepProposal.rank: expected 1…choices ({self.choices}), got {self.rank!r}")

    @property
    def right(self) -> bool:
        """The first proposal was the wanted action."""
        return self.proposal is not None and self.proposal == self.wanted

    @property
    def unaided(self) -> bool:
        """Right, from the model, with no memory hint in the prompt."""
        return self.right and self.source == "llm" and not self.hinted

    def to_dict(self) -> dict:
        return {**asdict(self), "right": self.right, "unaided": self.unaided}


def rank_of(wanted: SemanticAction, scores: dict[str, float] | None) -> tuple[int | None, int | None]:
    """(rank of ``wanted`` among the scored replies, 1 = best, ties counted in its favour; number of
    replies), or (None, None) without scores, (None, n) if ``wanted`` was not among them."""
    if not scores:
        return None, None
    score = scores.get(wanted.reply)
    if score is None:
        return None, len(scores)
    return 1 + sum(1 for other in scores.values() if other > score), len(scores)


class ProposalLog:
    """An event listener that keeps the first ``planner_reply`` per step of ``steps`` and the step of
    every correction; ``progress()`` gives the index of the step the person wants now."""

    def __init__(self, steps: tuple[TaskStep, ...], progress: Callable[[], int]) -> None:
        self.steps = steps
        self.progress = progress
        self._first: dict[int, StepProposal] = {}
        self.corrected_steps: list[int] = []    # the step the person wanted at each correction, in order

    def __call__(self, event: dict) -> None:
        if event["type"] == "correction_detected":
            self.corrected_steps.append(self.progress())
        if event["type"] != "planner_reply":
            return
        index = self.progress()
        if index >= len(self.steps) or index in self._first:
            return
        wanted = self.steps[index].wanted
        rank, choices = rank_of(wanted, event.get("scores"))
        self._first[index] = StepProposal(index, wanted.text, event.get("action"), event.get("source"),
                                          bool(event.get("hinted")), rank, choices)

    @property
    def proposals(self) -> tuple[StepProposal, ...]:
        """One per step, in order; a step never reached has ``proposal`` None."""
        return tuple(self._first.get(i, StepProposal(i, s.wanted.text)) for i, s in enumerate(self.steps))


def proposal_figures(proposals: tuple[StepProposal, ...]) -> dict:
    """The summary's figures: per step, and the shares of all steps right unaided and right at first
    proposal (a step never reached counts as not right)."""
    n = len(proposals)
    return {"proposals": [p.to_dict() for p in proposals],
            "unaided_share": round(sum(p.unaided for p in proposals) / n, 4) if n else None,
            "first_proposal_share": round(sum(p.right for p in proposals) / n, 4) if n else None,
            "ranks": [p.rank for p in proposals]}
