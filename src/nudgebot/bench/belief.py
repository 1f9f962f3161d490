"""Belief-update benchmark: nudgebot's filter against pfilter on the same model.

Both filters track the same 6-DoF DS model (particles ``(p*, q*, A_p, A_o)``), the
same observation (a measured twist), the same Gaussian weight, noise and
replenishment (a fraction ``1 − c`` of particles redrawn over the dictionary's DS
actions: pfilter's prior draws them at random, nudgebot spreads them evenly), and
the same particle count. pfilter is configured as its documentation intends:
callbacks that take and return whole ``(N, ·)`` arrays. That vectorised pfilter is
the headline (``pfilter_hz``, ``ratio``). A second pfilter whose ``observe_fn``
builds a validated ``DSAction`` per particle per update is reported beside it as
``pfilter_per_particle_hz``: it times the Python loop, not the filter.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from nudgebot.belief.filter import BeliefConfig, BeliefFilter
from nudgebot.ds import DSAction, ds_velocity
from nudgebot.errors import NudgebotError
from nudgebot.task.actions import ActionDictionary, SemanticAction, Verb
from nudgebot.task.scene import kitchen

CONFIDENCE = 0.5  # mid-correction: half the particles replenished every update


def _workload(seed: int):
    dictionary = ActionDictionary(kitchen().with_holdings(robot="cooking pot"))
    planned = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the counter"))
    intended = dictionary.to_ds(SemanticAction(Verb.PLACE, "on the stove"))
    rng = np.random.default_rng(seed)
    pose_p = planned.position + rng.normal(0, 0.05, 3)
    pose_q = planned.orientation
    twist = intended.velocity(pose_p, pose_q)
    return dictionary, planned, pose_p, pose_q, twist


def _rate(step: Callable[[], object], min_updates: int, min_seconds: float) -> float:
    for _ in range(max(3, min_updates // 50)):  # warm-up
        step()
    count, start = 0, time.perf_counter()
    while count < min_updates or time.perf_counter() - start < min_seconds:
        step()
        count += 1
    return count / (time.perf_counter() - start)


def nudgebot_rate(particles: int, min_updates: int = 500, min_seconds: float = 1.0, seed: int = 0) -> float:
    dictionary, planned, pose_p, pose_q, twist = _workload(seed)
    belief = BeliefFilter(BeliefConfig(particles=particles), np.random.default_rng(seed))
    belief.set_candidates(dictionary.arrays)
    belief.reset_to(planned)
    return _rate(lambda: belief.update(pose_p, pose_q, twist, CONFIDENCE), min_updates, min_seconds)


def observe_twists(rows: np.ndarray, pose_p: np.ndarray, pose_q: np.ndarray, vectorised: bool) -> np.ndarray:
    """Each particle's predicted twist at the pose ``(pose_p (3,), pose_q (4,) wxyz)``, world frame.

    ``rows`` (N, 9): ``p* (3), q* (4), A_p, A_o``; returns (N, 6). ``vectorised`` computes all rows in one
    array call (pfilter's intended use); otherwise one validated ``DSAction`` per row (the slow reference).
    """
    if vectorised:
        return ds_velocity(pose_p, pose_q, rows[:, :3], rows[:, 3:7], rows[:, 7], rows[:, 8])
    return np.array([DSAction.from_scalar_gains(row[:3], row[3:7], row[7], row[8]).velocity(pose_p, pose_q)
                     for row in rows])


def make_pfilter(particles: int, vectorised: bool, seed: int = 0):
    """A pfilter.ParticleFilter with nudgebot's model; returns (filter, observation)."""
    try:
        import pfilter
    except ImportError:  # pragma: no cover - dev extra
        raise NudgebotError("bench belief: pfilter is not installed; expected `pip install -e .[dev]`") from None
    dictionary, planned, pose_p, pose_q, twist = _workload(seed)
    config = BeliefConfig(particles=particles)
    cand = dictionary.arrays
    rows = np.column_stack((cand.position, cand.orientation, cand.a_pos, cand.a_rot))  # (K, 9)
    rng = np.random.default_rng(seed)
    np.random.seed(seed)  # pfilter resamples with numpy's global generator; nudgebot never does
    s = 1.0 - CONFIDENCE

    def prior(n):
        return rows[rng.integers(len(rows), size=n)]

    def noise(x, **_):
        scale = np.array([config.noise_goal_pos_m[0] + s * (config.noise_goal_pos_m[1] - config.noise_goal_pos_m[0])] * 3
                         + [config.noise_goal_rot_rad[0] + s * (config.noise_goal_rot_rad[1] - config.noise_goal_rot_rad[0])] * 4
                         + [config.noise_a_pos[1], config.noise_a_rot[1]])
        x = x + rng.standard_normal(x.shape) * scale
        x[:, 3:7] /= np.linalg.norm(x[:, 3:7], axis=1, keepdims=True)
        x[:, 7] = np.clip(x[:, 7], *config.a_pos_range)
        x[:, 8] = np.clip(x[:, 8], *config.a_rot_range)
        return x

    def observe(x, **_):
        return observe_twists(x, pose_p, pose_q, vectorised)

    sigma = np.array([config.sigma_trans_m_s] * 3 + [config.sigma_rot_rad_s] * 3)

    def weight(hypotheses, observed, **_):
        return np.exp(-np.sum(((hypotheses - observed) / sigma) ** 2, axis=1))

    pf = pfilter.ParticleFilter(
        prior_fn=prior, observe_fn=observe,
        n_particles=particles, dynamics_fn=lambda x, **_: x, noise_fn=noise, weight_fn=weight,
        resample_proportion=s)
    return pf, twist


def pfilter_rate(particles: int, vectorised: bool = True, min_updates: int = 20, min_seconds: float = 1.0,
                 seed: int = 0) -> float:
    pf, twist = make_pfilter(particles, vectorised, seed)
    return _rate(lambda: pf.update(twist), min_updates, min_seconds)


def bench_belief(particles: int = 1000, seconds: float = 1.0, seed: int = 0) -> dict:
    """One run timing both filters; figures in updates per second.

    ``pfilter_hz`` and ``ratio`` are against pfilter with whole-array callbacks;
    ``pfilter_per_particle_hz`` and ``ratio_vs_per_particle`` against one ``DSAction`` per particle.
    """
    if particles < 2:
        raise NudgebotError(f"bench belief: --particles expected >= 2, got {particles}")
    ours = nudgebot_rate(particles, min_seconds=seconds, seed=seed)
    theirs = pfilter_rate(particles, vectorised=True, min_seconds=seconds, seed=seed)
    theirs_per_particle = pfilter_rate(particles, vectorised=False, min_seconds=seconds, seed=seed)
    return {
        "particles": particles,
        "nudgebot_hz": round(ours, 1),
        "pfilter_hz": round(theirs, 1),
        "ratio": round(ours / theirs, 2),
        "pfilter_per_particle_hz": round(theirs_per_particle, 2),
        "ratio_vs_per_particle": round(ours / theirs_per_particle, 1),
        "model": "6-DoF DS (p*, q*, A_p, A_o), twist observation, replenishment 1 - c = 0.5",
        "pfilter_callbacks": "whole-array (N, 9) -> (N, 6); per_particle: one DSAction per particle",
    }
