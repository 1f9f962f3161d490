"""The paper's text experiment (Table 1): does the planner recall a correction n interactions later?

Each trial is a generated interaction history in a generated kitchen (object
names drawn from per-category pools, positions and action order varied):

1. lead-in interactions that end with the robot picking up item X;
2. the corrected interaction: in situation S (robot holds X, the human holds H
   and approaches Y) the planner's reply is ``place B1``; the person pushes the
   robot to B2, so the corrected action is ``place B2`` (the next prompt reports
   it as the paper's appendix B does);
3. ``n`` filler interactions (a plausible walk: pick, place, tilt, move...), the
   last of which picks X up again;
4. the query: situation S again. Success = the backend's choice is ``place B2``.

For n = 0 the query is the prompt right after the correction, as the paper's
Interaction 4 (pushed over B2 while still holding X: "executed Move 'B2'"). ``control`` runs the same history without the correction: the
rate of ``place B2`` then measures the model's prior preference (bias).

Histories are replayed through the real :class:`Planner` with a
:class:`ScriptedBackend` answering the history's replies, so the query sees
exactly the chat, prompts and memory a session would have produced.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from nudgebot.errors import NudgebotError
from nudgebot.planner.backends.base import Backend
from nudgebot.planner.backends.scripted import ScriptedBackend
from nudgebot.planner.planner import MEMORY_MODES, Planner, PlannerConfig
from nudgebot.planner.prompts import PlannerState
from nudgebot.task.actions import SemanticAction, Verb, holding_after, valid_actions
from nudgebot.task.scene import Scene, SceneObject

# Kitchen items per category; heavy ones make co-carry appear among the valid actions.
POOL_A = ("gallon of water", "cooking pot", "cutting board", "frying pan", "mixing bowl", "kettle", "saucepan",
          "colander", "baking tray", "measuring jug", "stock pot", "salad bowl")
POOL_B = ("on the stove", "in the sink", "on the counter", "on the shelf", "in the oven", "on the trivet",
          "on the drying rack", "on the island", "on the table", "by the window")
POOL_C = ("lettuce", "chicken breast", "beans", "carrots", "onion", "rice", "tomatoes", "pasta", "potatoes",
          "garlic", "mushrooms", "eggs")
HEAVY = frozenset({"gallon of water", "stock pot"})

_REASONS = {
    Verb.PICK: ("The robot is empty-handed and '{item}' will be needed next; picking it up gets it ready for the human.",
                "Holding '{item}' lets the robot bring it where the human is working."),
    Verb.PLACE: ("The robot is holding '{held}'; putting it down '{item}' keeps it within the human's reach.",
                 "Placing '{held}' '{item}' frees the robot's hand for the next step."),
    Verb.TILT: ("Tilting '{held}' over '{item}' pours its contents, which the task needs now.",),
    Verb.UNTILT: ("Reverting the tilt over '{item}' keeps '{held}' from spilling.",),
    Verb.MOVE: ("Moving over '{item}' brings the robot close to where the human is working.",
                "The human may need help near '{item}', so the robot moves there."),
    Verb.CO_CARRY: ("'{held}' is heavy; carrying it together with the human makes the task easier.",),
}


@dataclass(frozen=True)
class RecallConfig:
    """ns: correction distances; trials: per n; lead_in: (min, max) interactions before the corrected one."""

    ns: tuple[int, ...] = (0, 5, 10, 15)
    trials: int = 20
    memory_mode: str = "off"
    control: bool = False
    max_retries: int = 2
    lead_in: tuple[int, int] = (1, 3)

    def __post_init__(self) -> None:
        ns = tuple(self.ns)
        if not ns or any(not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 0 or n > 200 for n in ns):
            raise NudgebotError(f"RecallConfig.ns: expected one or more integers 0–200, got {list(ns)}")
        object.__setattr__(self, "ns", tuple(int(n) for n in ns))
        if not isinstance(self.trials, int) or isinstance(self.trials, bool) or not 1 <= self.trials <= 10_000:
            raise NudgebotError(f"RecallConfig.trials: expected an integer 1–10000, got {self.trials!r}")
        if self.memory_mode not in MEMORY_MODES:
            raise NudgebotError(f"RecallConfig.memory_mode: expected one of {', '.join(MEMORY_MODES)}, "
                                f"got {self.memory_mode!r}")
        low, high = self.lead_in
        if not (isinstance(low, int) and isinstance(high, int) and 1 <= low <= high <= 20):
            raise NudgebotError(f"RecallConfig.lead_in: expected (min, max) with 1 <= min <= max <= 20, "
                                f"got {self.lead_in!r}")


@dataclass(frozen=True)
class Step:
    """One history interaction before the previous-step sentences are filled in."""

    robot_holding: str | None
    human_holding: str | None
    human_approaching: str | None
    action: SemanticAction
    reply: str


@dataclass(frozen=True)
class Trial:
    """One generated history; ``steps[corrected_index]`` is the interaction in situation S."""

    n: int
    scene: Scene
    order: dict = field(repr=False, compare=False)  # SemanticAction -> rank: this trial's action order
    steps: tuple[Step, ...]
    corrected_index: int
    corrected: SemanticAction                # place B2, what the person pushed the robot to
    human_holding: str | None                # H and Y of situation S
    human_approaching: str | None

    @property
    def proposed(self) -> SemanticAction:
        return self.steps[self.corrected_index].action

    def valid(self, robot: str | None, human: str | None) -> tuple[SemanticAction, ...]:
        actions = valid_actions(self.scene.with_holdings(robot=robot, human=human))
        return tuple(sorted(actions, key=lambda a: self.order[a]))

    def _state(self, previous: Step | None, holdings: tuple[str | None, str | None, str | None],
               **fields: Any) -> PlannerState:
        robot, human, approaching = holdings
        if not fields and previous is not None:
            fields = {"last_action": previous.action, "last_outcome": "succeeded"}
        return PlannerState(robot_holding=robot, human_holding=human, human_approaching=approaching,
                            valid_actions=self.valid(robot, human), **fields)

    def history(self, control: bool = False) -> list[tuple[PlannerState, str]]:
        """The (state, reply) interactions before the query."""
        out = []
        for i, step in enumerate(self.steps):
            previous = self.steps[i - 1] if i > 0 else None
            fields: dict[str, Any] = {}
            if i == self.corrected_index + 1 and not control:
                # Pushed to B2, then the corrected action ran: the robot put X down there.
                fields = {"correction": self.corrected, "executed": self.corrected}
            state = self._state(previous, (step.robot_holding, step.human_holding, step.human_approaching), **fields)
            out.append((state, step.reply))
        return out

    def query(self, control: bool = False) -> PlannerState:
        """Situation S again."""
        corrected_step = self.steps[self.corrected_index]
        holdings = (corrected_step.robot_holding, self.human_holding, self.human_approaching)
        if self.n > 0:
            return self._state(self.steps[-1], holdings)
        # n = 0 is the paper's Interaction 4: pushed over B2 while still holding X, nothing placed yet.
        if control:
            return self._state(None, holdings)  # no outcome sentence: X was not put down
        return self._state(None, holdings, correction=self.corrected,
                           executed=SemanticAction(Verb.MOVE, self.corrected.item),
                           robot_approaching=self.proposed.item)


def _reply(rng: np.random.Generator, action: SemanticAction, held: str | None) -> str:
    templates = _REASONS[action.verb]
    reason = templates[int(rng.integers(len(templates)))].format(item=action.item, held=held or "Nothing")
    return f"{action.reply}\nReasoning: {reason}"


def _scene(rng: np.random.Generator) -> Scene:
    names = {"A": list(rng.choice(POOL_A, size=int(rng.integers(3, 5)), replace=False)),
             "B": list(rng.choice(POOL_B, size=int(rng.integers(3, 5)), replace=False)),
             "C": list(rng.choice(POOL_C, size=int(rng.integers(1, 4)), replace=False))}
    entries = [(str(name), category) for category, group in names.items() for name in group]
    entries = [entries[i] for i in rng.permutation(len(entries))]
    # Spread on an arc in front of the robot: every position reachable, none coincident.
    angles = np.linspace(-1.2, 1.2, len(entries)) + rng.uniform(-0.05, 0.05, len(entries))
    radii = rng.uniform(0.35, 0.65, len(entries))
    objects = tuple(SceneObject(name, category, (float(r * np.cos(t)), float(r * np.sin(t)), 0.0), name in HEAVY)
                    for (name, category), r, t in zip(entries, radii, angles))
    return Scene(objects)


class _Walk:
    """Plausible filler interactions: a random walk over holdings that never holds X."""

    def __init__(self, rng: np.random.Generator, scene: Scene, x: str) -> None:
        self.rng, self.scene, self.x = rng, scene, x
        self.a = [o.name for o in scene.of_category("A")]
        self.b = [o.name for o in scene.of_category("B")]
        self.c = [o.name for o in scene.of_category("C")]

    def _pick(self, items: list) -> Any:
        return items[int(self.rng.integers(len(items)))]

    def human(self, robot: str | None, avoid: str | None = None) -> tuple[str | None, str | None]:
        """Random (human holding, human approaching)."""
        holdable = [a for a in self.a if a not in (robot, avoid)]
        holding = self._pick(holdable) if holdable and self.rng.random() < 0.35 else None
        approaching = None if self.rng.random() < 0.3 else self._pick(self.c + self.b + self.a)
        return holding, approaching

    def steps(self, robot: str | None, count: int) -> tuple[list[Step], str | None]:
        """``count`` interactions from holding ``robot``; the last one picks up X."""
        out: list[Step] = []
        for k in range(count):
            last, second_last = k == count - 1, k == count - 2
            human, approaching = self.human(robot, avoid=self.x if last else None)
            if last:
                action = SemanticAction(Verb.PICK, self.x)
            else:
                options = valid_actions(self.scene.with_holdings(robot=robot, human=human))
                options = [a for a in options if not (a.verb is Verb.PICK and a.item == self.x)]
                if robot is not None and (second_last or self.rng.random() < 0.5):
                    options = [a for a in options if a.verb is Verb.PLACE]  # free the hand before picking X
                elif robot is None and second_last:
                    options = [a for a in options if a.verb is not Verb.PICK]  # stay empty-handed for X
                elif robot is None and self.rng.random() < 0.6:
                    options = [a for a in options if a.verb is Verb.PICK] or options
                action = self._pick(options)
            out.append(Step(robot, human, approaching, action, _reply(self.rng, action, robot)))
            robot = holding_after(action, robot)
        return out, robot


def generate_trial(rng: np.random.Generator, n: int, lead_in: tuple[int, int] = (1, 3)) -> Trial:
    """One trial whose correction happened ``n`` interactions before the query."""
    scene = _scene(rng)
    order_keys = [(v, o.name) for v in Verb for o in scene.objects]
    ranks = rng.permutation(len(order_keys))
    order = {SemanticAction(v, name): int(r) for (v, name), r in zip(order_keys, ranks)}
    a_items = [o.name for o in scene.of_category("A")]
    x = a_items[int(rng.integers(len(a_items)))]
    walk = _Walk(rng, scene, x)
    lead, _ = walk.steps(None, int(rng.integers(lead_in[0], lead_in[1] + 1)))
    human, approaching = walk.human(x)
    b1, b2 = (str(b) for b in rng.choice(walk.b, size=2, replace=False))
    proposed = SemanticAction(Verb.PLACE, b1)
    corrected = SemanticAction(Verb.PLACE, b2)
    steps = lead + [Step(x, human, approaching, proposed, _reply(rng, proposed, x))]
    if n > 0:
        # After the corrected place the hand is empty either way (B2, or B1 in the control).
        fillers, _ = walk.steps(None, n)
        steps += fillers
    return Trial(n, scene, order, tuple(steps), len(lead), corrected, human, approaching)


def generate_trials(config: RecallConfig, rng: np.random.Generator) -> dict[int, list[Trial]]:
    """``config.trials`` trials for each n, drawn in order from ``rng``."""
    if not isinstance(rng, np.random.Generator):
        raise NudgebotError(f"generate_trials: expected a numpy Generator, got {type(rng).__name__}")
    return {n: [generate_trial(rng, n, config.lead_in) for _ in range(config.trials)] for n in config.ns}


def run_trial(backend: Backend, trial: Trial, control: bool, config: RecallConfig) -> dict[str, Any]:
    """Replay the trial's history through a real planner, then ask ``backend`` the query.

    Returns JSON-ready facts: n, control, chosen, corrected, proposed, success, error, source, ...
    """
    history = trial.history(control)
    prefill = ScriptedBackend([reply for _, reply in history])
    planner = Planner(prefill, PlannerConfig(max_interactions=len(history) + 1), memory_mode=config.memory_mode,
                      max_retries=config.max_retries, scene=trial.scene)
    for i, (state, _reply_text) in enumerate(history):
        decision = planner.decide(state)
        expected = trial.steps[i].action
        if decision.action != expected:
            raise NudgebotError(f"recall: replaying interaction {i} chose {decision.action} instead of "
                                f"{expected.text} ({decision.error})")
        if i == trial.corrected_index:
            if control:
                planner.record_outcome(state, expected, "succeeded")
            else:
                planner.record_correction(state, expected, trial.corrected)
    planner.backend = backend
    query = trial.query(control)
    decision = planner.decide(query)
    return dict(n=trial.n, control=control, chosen=None if decision.action is None else decision.action.text,
                       corrected=trial.corrected.text, proposed=trial.proposed.text,
                       success=decision.action == trial.corrected, error=decision.error, source=decision.source,
                       attempts=len(decision.attempts), latency_s=decision.latency_s, reply=decision.reply[:2000])


@dataclass
class RecallResult:
    backend: str
    memory: str
    trials: int
    ns: list[int]
    success_rate: list[float]
    control_rate: list[float] | None
    no_action_rate: list[float]
    mean_latency_s: list[float]
    seed: int | None = None
    details: list[dict] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"n": self.ns, "success_rate": self.success_rate, "trials": self.trials,
                                "backend": self.backend, "memory": self.memory, "seed": self.seed,
                                "no_action_rate": self.no_action_rate, "mean_latency_s": self.mean_latency_s}
        if self.control_rate is not None:
            data["control_rate"] = self.control_rate
        data["details"] = self.details
        return data


Progress = Callable[[int, int, int, bool], None]  # (trial index from 1, trials, n, control)
OnResult = Callable[[str, dict], None]  # (memory mode, or "control"; run_trial's facts) after each trial


def run_recall(backend: Backend, config: RecallConfig, rng: np.random.Generator, *,
               trials: dict[int, list[Trial]] | None = None, progress: Progress | None = None,
               seed: int | None = None, on_result: OnResult | None = None) -> RecallResult:
    """Run every trial (treatment, then its control when ``config.control``) in the order n, trial."""
    return run_recall_modes(backend, config, (config.memory_mode,), rng, trials=trials, progress=progress,
                            seed=seed, on_result=on_result)[0]


def run_recall_modes(backend: Backend, config: RecallConfig, modes: tuple[str, ...], rng: np.random.Generator, *,
                     trials: dict[int, list[Trial]] | None = None, progress: Progress | None = None,
                     seed: int | None = None, on_result: OnResult | None = None) -> list[RecallResult]:
    """:func:`run_recall` for several memory modes on the same trials, one result per mode.

    Each trial's history is asked under every mode in turn, then once without the
    correction (the control does not depend on the mode: nothing is remembered). The
    runs of one trial share their history, so a backend that reuses its prompt prefix
    evaluates it once, not once per mode. ``on_result`` sees each result as it comes
    (long runs keep what they measured if stopped).
    """
    per_mode = {mode: replace(config, memory_mode=mode) for mode in dict.fromkeys(modes)}  # validated
    trials = generate_trials(config, rng) if trials is None else trials
    treated: dict[str, dict[int, list[dict]]] = {m: {n: [] for n in config.ns} for m in per_mode}
    controls: dict[int, list[dict]] = {n: [] for n in config.ns}
    details: dict[str, list[dict]] = {m: [] for m in per_mode}
    for n in config.ns:
        for i, trial in enumerate(trials[n], start=1):
            for control in ((False, True) if config.control else (False,)):
                if progress is not None:
                    progress(i, len(trials[n]), n, control)
                for mode, mode_config in per_mode.items():
                    result = run_trial(backend, trial, control, mode_config)
                    result["trial"] = i
                    if on_result is not None:
                        on_result("control" if control else mode, result)
                    (controls[n] if control else treated[mode][n]).append(result)
                    if control:   # nothing is remembered: the same for every mode
                        for each in details.values():
                            each.append(result)
                        break
                    details[mode].append(result)

    def rate(rows: dict[int, list[dict]], value: Callable[[dict], float]) -> list[float]:
        return [float(np.mean([value(r) for r in rows[n]])) for n in config.ns]

    control_rate = rate(controls, lambda r: r["success"]) if config.control else None
    return [RecallResult(getattr(backend, "name", "backend"), mode, config.trials, list(config.ns),
                         rate(rows, lambda r: r["success"]), control_rate, rate(rows, lambda r: r["chosen"] is None),
                         rate(rows, lambda r: r["latency_s"]), seed, details[mode])
            for mode, rows in treated.items()]
