"""Split-conformal prediction over the planner's options (after KnowNo, Ren et al. 2023).

The embedded backend scores every valid reply; a softmax turns the scores into probabilities over the
options. On a calibration set of (scores, the wanted option) the nonconformity of one row is
1 − p(wanted). With n rows and a miscoverage ε, q̂ is the ⌈(n + 1)(1 − ε)⌉-th smallest nonconformity
(1 when that rank exceeds n: every option is kept), and the prediction set of a new query is every option
with p ≥ 1 − q̂. For rows exchangeable with the calibration rows the set holds the wanted option with
probability at least 1 − ε (and below 1 − ε + 1/(n + 1) when the scores have no ties). The set is never
empty: with no option over the threshold it is the top one.

The calibration rows ship with the package (``conformal_calibration.json``, written by
``tools/conformal_calibrate.py``; docs/asking.md), one set per kind of prompt: ``plain`` and ``hinted``
(a prompt that states a remembered action, whose scores are distributed otherwise).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from typing import Mapping, Sequence

import numpy as np

from nudgebot.errors import NudgebotError

PROMPT_KINDS = ("plain", "hinted")
CALIBRATION_FILE = "conformal_calibration.json"


def check_epsilon(epsilon: object, what: str = "epsilon") -> float:
    """``epsilon`` as a float in (0, 1), else a NudgebotError naming ``what``."""
    if isinstance(epsilon, bool) or not isinstance(epsilon, (int, float)) or not 0.0 < float(epsilon) < 1.0:
        raise NudgebotError(f"{what}: expected a miscoverage strictly between 0 and 1, got {epsilon!r}")
    return float(epsilon)


def softmax(scores: Mapping[str, float]) -> dict[str, float]:
    """The options' probabilities from their scores (higher is better), in the scores' order."""
    if not scores:
        raise NudgebotError("softmax: expected at least one scored option, got none")
    values = np.array([float(v) for v in scores.values()])
    if not np.all(np.isfinite(values)):
        raise NudgebotError(f"softmax: expected finite scores, got {dict(scores)!r}")
    weights = np.exp(values - values.max())
    weights /= weights.sum()
    return {k: float(p) for k, p in zip(scores, weights)}


def nonconformity(probabilities: Mapping[str, float], wanted: str) -> float:
    """1 − p(wanted); the wanted option must be one of the options."""
    if wanted not in probabilities:
        raise NudgebotError(f"nonconformity: the wanted option {wanted!r} is not among the options "
                            f"{list(probabilities)}")
    return 1.0 - float(probabilities[wanted])


def quantile(nonconformities: Sequence[float], epsilon: float) -> float:
    """q̂: the ⌈(n + 1)(1 − ε)⌉-th smallest of the n calibration nonconformities (1 if that is past n)."""
    epsilon = check_epsilon(epsilon)
    values = np.sort(np.asarray(nonconformities, dtype=float))
    if values.ndim != 1 or len(values) == 0 or not np.all(np.isfinite(values)):
        raise NudgebotError("conformal quantile: expected one or more finite calibration scores")
    n = len(values)
    # the small slack keeps e.g. (19 + 1)(1 − 0.05) = 19 from rounding up to 20
    rank = math.ceil((n + 1) * (1.0 - epsilon) - 1e-9)
    return 1.0 if rank > n else float(values[max(rank, 1) - 1])


def prediction_set(probabilities: Mapping[str, float], q_hat: float) -> tuple[str, ...]:
    """The options with p ≥ 1 − q̂, most probable first; the top option alone if none is."""
    if not probabilities:
        raise NudgebotError("prediction set: expected at least one option, got none")
    ranked = sorted(probabilities, key=lambda k: -probabilities[k])
    # a relative slack so that the calibration row whose nonconformity is q̂ is covered despite rounding
    kept = tuple(k for k in ranked if probabilities[k] >= 1.0 - q_hat - 1e-12)
    return kept or (ranked[0],)


@dataclass(frozen=True)
class Calibration:
    """Nonconformity scores of the calibration rows, per kind of prompt (:data:`PROMPT_KINDS`)."""

    scores: Mapping[str, tuple[float, ...]]

    def __post_init__(self) -> None:
        if not isinstance(self.scores, Mapping) or set(self.scores) != set(PROMPT_KINDS):
            raise NudgebotError(f"conformal calibration: expected scores for {', '.join(PROMPT_KINDS)}, "
                                f"got {sorted(self.scores) if isinstance(self.scores, Mapping) else self.scores!r}")
        checked = {}
        for kind in PROMPT_KINDS:
            values = tuple(float(v) for v in self.scores[kind])
            if not values or not all(0.0 <= v <= 1.0 for v in values):
                raise NudgebotError(f"conformal calibration: {kind}: expected one or more scores in [0, 1]")
            checked[kind] = values
        object.__setattr__(self, "scores", checked)

    def q_hat(self, epsilon: float, hinted: bool) -> float:
        return quantile(self.scores["hinted" if hinted else "plain"], epsilon)

    @classmethod
    def from_dict(cls, data: Mapping) -> "Calibration":
        if not isinstance(data, Mapping) or not isinstance(data.get("nonconformity"), Mapping):
            raise NudgebotError("conformal calibration: expected an object with a \"nonconformity\" mapping")
        return cls(dict(data["nonconformity"]))


def shipped_calibration() -> Calibration:
    """The calibration the package ships (docs/asking.md)."""
    text = resources.files("nudgebot.planner").joinpath(CALIBRATION_FILE).read_text(encoding="utf-8")
    return Calibration.from_dict(json.loads(text))


@dataclass(frozen=True)
class AskConfig:
    """Asking by waiting: ``epsilon`` the miscoverage (the set holds the wanted action with probability
    at least 1 − ε), ``wait_s`` how long the robot waits for a nudge before it takes the top option."""

    epsilon: float = 0.1
    wait_s: float = 4.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "epsilon", check_epsilon(self.epsilon, "--ask-epsilon"))
        if isinstance(self.wait_s, bool) or not isinstance(self.wait_s, (int, float)) \
                or not 0.0 < float(self.wait_s) <= 600.0 or not math.isfinite(self.wait_s):
            raise NudgebotError(f"--ask-wait: expected seconds in (0, 600], got {self.wait_s!r}")
        object.__setattr__(self, "wait_s", float(self.wait_s))


class Asker:
    """The prediction set of a decision's scores at ``config.epsilon`` (q̂ per kind of prompt)."""

    def __init__(self, config: AskConfig, calibration: Calibration | None = None) -> None:
        self.config = config
        calibration = calibration if calibration is not None else shipped_calibration()
        self.q_hat = {hinted: calibration.q_hat(config.epsilon, hinted) for hinted in (False, True)}

    def candidates(self, scores: Mapping[str, float], hinted: bool) -> tuple[str, ...]:
        """The replies (``# Verb ; item &``) of the prediction set, most probable first."""
        return prediction_set(softmax(scores), self.q_hat[bool(hinted)])
