"""Particle filter over DS parameters (paper §II-C, §II-E; DESIGN.md "Belief").

Each particle is a DS action ``(p*, q*, A_p, A_o)``. One update, given the
current end-effector pose, the measured twist and the confidence ``c``:

1. predict: zero dynamics plus Gaussian noise whose scale moves from the
   table's low value (c = 1) to its high value (c = 0);
2. weigh: ``log wᵢ = −‖v − vᵢ‖²/σ_v² − ‖ω − ωᵢ‖²/σ_ω²`` with ``ẋᵢ = Aᵢ d(x, x*ᵢ)``,
   normalised in log space (no underflow, no NaN);
3. estimate: weighted mean (Markley's quaternion average), posterior mass per
   dictionary action, effective sample size;
4. systematic resampling, then a fraction ``r = 1 − c`` of the particles
   replaced by draws uniform over the valid DS actions (the candidates).

Configured with ``observe_rotation=False`` the same filter estimates which
object a person's hand approaches from hand velocities (3,).

Everything is vectorised over particles; there is no Python loop over them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot.actions import DSActionSet
from nudgebot.ds import A_POS_RANGE, A_ROT_RANGE, DSAction
from nudgebot.errors import NudgebotError
from nudgebot.geometry import average_quat_columns, normalize_quat


@dataclass(frozen=True)
class BeliefConfig:
    """Filter settings. Noise scales are per update (std), low at c = 1, high at c = 0.

    Defaults are the paper's table where it gives one: dynamics noise 3e-4…4e-3 (A_p),
    2e-4…8.5e-3 (A_o), goal-rotation noise 2e-4…8.5e-3 rad; the goal-position noise
    (not in the table) is ours. sigma_* are the observation scales (m/s, rad/s).
    """

    particles: int = 1000
    observe_rotation: bool = True
    sigma_trans_m_s: float = 0.05
    sigma_rot_rad_s: float = 0.15
    noise_goal_pos_m: tuple[float, float] = (1e-4, 2e-3)
    noise_goal_rot_rad: tuple[float, float] = (2e-4, 8.5e-3)
    noise_a_pos: tuple[float, float] = (3e-4, 4e-3)
    noise_a_rot: tuple[float, float] = (2e-4, 8.5e-3)
    a_pos_range: tuple[float, float] = A_POS_RANGE
    a_rot_range: tuple[float, float] = A_ROT_RANGE
    rotation_weight_m_per_rad: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.particles, int) or self.particles < 2:
            raise NudgebotError(f"BeliefConfig.particles: expected an integer >= 2, got {self.particles!r}")
        for name in ("sigma_trans_m_s", "sigma_rot_rad_s", "rotation_weight_m_per_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise NudgebotError(f"BeliefConfig.{name}: expected a finite number > 0, got {value!r}")
        for name in ("noise_goal_pos_m", "noise_goal_rot_rad", "noise_a_pos", "noise_a_rot"):
            low, high = getattr(self, name)
            if not (0 <= low <= high and math.isfinite(high)):
                raise NudgebotError(f"BeliefConfig.{name}: expected 0 <= low <= high, got {(low, high)}")
        for name in ("a_pos_range", "a_rot_range"):
            low, high = getattr(self, name)
            if not (low < high < 0):
                raise NudgebotError(f"BeliefConfig.{name}: expected low < high < 0, got {(low, high)}")


class BeliefEstimate:
    """One update's read-out. ``mass`` is computed on first access (it is not needed to filter)."""

    __slots__ = ("action", "ess", "resample_rate", "replenished", "_weighed", "_mass", "_filter")

    def __init__(self, action: DSAction, ess: float, resample_rate: float, replenished: int,
                 weighed: np.ndarray, weights: np.ndarray, belief: "BeliefFilter") -> None:
        self.action = action                # weighted-mean DS action (x̂*, Â)
        self.ess = ess                      # effective sample size of the weights, in [1, N]
        self.resample_rate = resample_rate  # r = 1 − c used for replenishment
        self.replenished = replenished      # particles replaced this update
        self._weighed = (weighed, weights)  # (9, N) particles as weighed, (N,) their weights
        self._mass: np.ndarray | None = None
        self._filter = belief

    @property
    def mass(self) -> np.ndarray:
        """(K,) posterior mass per candidate (dictionary) action, sums to 1 (paper Fig. 3 g)."""
        if self._mass is None:
            self._mass = self._filter._mass(*self._weighed)
        return self._mass


# Rows of the particle state (9, N): attractor position, attractor quaternion, A_p, A_o.
# Row-major by quantity keeps every per-quantity operation on contiguous memory.
POS, QUAT, A_P, A_O = slice(0, 3), slice(3, 7), 7, 8
_CONJ = np.array([1.0, -1.0, -1.0, -1.0])
MAX_ABS_POSITION_M = 1e3
MAX_ABS_VELOCITY = 1e3


def _left_matrix(q: np.ndarray) -> np.ndarray:
    """L (4, 4) with ``q ⊗ r = L r`` for column quaternions r (wxyz)."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


class BeliefFilter:
    """The particle filter. State: ``state`` (9, N) = [p* (3) m, q* (4) wxyz, A_p, A_o 1/s], world.

    ``state`` is the first N columns of a (9, N + K) pool whose last K columns are the
    candidates, so resampling and replenishment are one gather from the pool.
    """

    def __init__(self, config: BeliefConfig, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise NudgebotError("BeliefFilter: expected an explicit numpy.random.Generator")
        self.config = config
        self.rng = rng
        n = config.particles
        self._pool = np.zeros((9, n))      # (9, N + K): particles, then candidates
        self.state = self._pool[:, :n]
        self.state[QUAT] = np.array([[1.0], [0.0], [0.0], [0.0]])
        self.state[A_P] = np.mean(config.a_pos_range)
        self.state[A_O] = np.mean(config.a_rot_range)
        self.weights = np.full(n, 1.0 / n)   # (N,) of the last weighing
        self._ancestors = np.arange(n)       # (N,) particle indices, for np.repeat
        self._gather = np.arange(n)          # (N + K,) pool columns of the next state; tail = candidates
        self.candidates: DSActionSet | None = None
        self._last: BeliefEstimate | None = None
        pairs = np.array([config.noise_goal_pos_m] * 3 + [config.noise_goal_rot_rad] * 4
                         + [config.noise_a_pos, config.noise_a_rot])  # (9, 2) low, high
        # Isotropic 4-D noise of std σ/2 on q, renormalised, is to first order a rotation by
        # δθ ~ N(0, σ² I₃) (its tangent part): one addition instead of a quaternion product.
        pairs[QUAT] *= 0.5
        if not config.observe_rotation:
            pairs[QUAT] = pairs[A_O] = 0.0
        self._noise_low = pairs[:, :1].astype(np.float32)                     # (9, 1)
        self._noise_span = (pairs[:, 1:] - pairs[:, :1]).astype(np.float32)    # (9, 1)
        self._gain_low = np.array([[config.a_pos_range[0]], [config.a_rot_range[0]]])   # (2, 1)
        self._gain_high = np.array([[config.a_pos_range[1]], [config.a_rot_range[1]]])  # (2, 1)

    @property
    def particles(self) -> np.ndarray:
        """(N, 9) view of the particles, one row per particle."""
        return self.state.T

    @property
    def position(self) -> np.ndarray:
        """(N, 3) m world attractor positions (a view)."""
        return self.state[POS].T

    @property
    def orientation(self) -> np.ndarray:
        """(N, 4) wxyz world attractor orientations (a view)."""
        return self.state[QUAT].T

    # -- configuration -------------------------------------------------------------------------------
    def set_candidates(self, candidates: DSActionSet) -> None:
        """The valid DS actions on perceived objects (K ≥ 1): replenishment draws and mass bins."""
        position = np.asarray(candidates.position, dtype=float).reshape(-1, 3)
        if position.shape[0] < 1 or not np.all(np.isfinite(position)):
            raise NudgebotError("BeliefFilter.set_candidates: expected at least one finite candidate (K, 3)")
        orientation = normalize_quat(np.asarray(candidates.orientation, dtype=float).reshape(-1, 4),
                                     "candidate orientation")
        columns = np.empty((9, position.shape[0]))
        columns[POS], columns[QUAT] = position.T, orientation.T
        columns[A_P] = np.clip(np.asarray(candidates.a_pos, dtype=float), *self.config.a_pos_range)
        columns[A_O] = np.clip(np.asarray(candidates.a_rot, dtype=float), *self.config.a_rot_range)
        self.candidates = DSActionSet(columns[POS].T, columns[QUAT].T, columns[A_P], columns[A_O])
        n = self.config.particles
        self._pool = np.concatenate((self.state, columns), axis=1)
        self.state = self._pool[:, :n]
        self._gather = np.arange(n + columns.shape[1])  # the candidate tail maps onto itself
        self._candidate_norm_sq = np.einsum("ij,ij->i", position, position)  # (K,) for the argmin

    def reset_to(self, action: DSAction) -> None:
        """A new planner action replaces every particle (paper §II-C)."""
        self.state[POS] = action.position[:, None]
        self.state[QUAT] = action.orientation[:, None]
        self.state[A_P] = np.clip(action.a_pos, *self.config.a_pos_range)
        self.state[A_O] = np.clip(action.a_rot, *self.config.a_rot_range)
        self.weights = np.full(self.config.particles, 1.0 / self.config.particles)
        self._last = None

    # -- the update ----------------------------------------------------------------------------------
    def update(self, position: np.ndarray, orientation: np.ndarray | None, twist: np.ndarray,
               confidence: float, velocity_scale: float = 1.0) -> BeliefEstimate:
        """One filter step.

        position (3,) m world — end effector (or hand); orientation (4,) wxyz world (ignored
        and may be None when ``observe_rotation`` is False); twist (6,) [m/s, rad/s] world, or
        (3,) m/s for position-only; confidence c in [0, 1]; velocity_scale in [0, 1]: the
        controller's soft-start factor on ẋ_d, so the observation model predicts what the
        robot is actually asked to do. Invalid input raises before any state changes.
        """
        position, orientation, twist, c = self._validated(position, orientation, twist, confidence)
        if self.candidates is None:
            raise NudgebotError("BeliefFilter.update: call set_candidates() with the valid DS actions first")
        if not 0.0 <= velocity_scale <= 1.0:
            raise NudgebotError(f"BeliefFilter.update: expected velocity_scale in [0, 1], got {velocity_scale!r}")
        self._predict(c)
        log_w = self._log_likelihood(position, orientation, twist, float(velocity_scale))
        top = log_w.max()
        if np.isfinite(top):
            log_w -= top  # log-space normalisation: the best particle has weight exp(0)
        else:
            # every particle overflowed (an absurd but finite observation): no information
            log_w[:] = 0.0
        weights = np.exp(log_w)
        weights /= weights.sum()
        self.weights = weights
        weighed = self.state
        estimate_action = self._weighted_mean(weights)
        ess = float(1.0 / np.dot(weights, weights))
        replenished = self._resample(weights, 1.0 - c)  # a new pool; ``weighed`` stays as it was
        self._last = BeliefEstimate(estimate_action, ess, 1.0 - c, replenished, weighed, weights, self)
        return self._last

    @property
    def last(self) -> BeliefEstimate | None:
        """The estimate of the last update (None right after a reset)."""
        return self._last

    def _validated(self, position, orientation, twist, confidence):
        # finite and physically plausible: larger values are sensor faults, and would overflow.
        # Plain-Python checks: on (3,)-sized inputs they cost less than numpy reductions.
        position = np.asarray(position, dtype=float)
        twist = np.asarray(twist, dtype=float)
        twist_size = 6 if self.config.observe_rotation else 3
        if position.shape != (3,) or not max(map(abs, position.tolist())) <= MAX_ABS_POSITION_M:
            raise NudgebotError(f"BeliefFilter.update: expected a finite position (3,) within "
                                f"±{MAX_ABS_POSITION_M:g} m, got {position.tolist()}")
        if twist.shape != (twist_size,) or not max(map(abs, twist.tolist())) <= MAX_ABS_VELOCITY:
            raise NudgebotError(f"BeliefFilter.update: expected a finite observed velocity ({twist_size},) "
                                f"within ±{MAX_ABS_VELOCITY:g} m/s, rad/s, got {twist.tolist()}")
        if self.config.observe_rotation:
            orientation = np.asarray(orientation, dtype=float)
            values = orientation.tolist() if orientation.shape == (4,) else None
            norm = math.sqrt(sum(v * v for v in values)) if values and all(map(math.isfinite, values)) else 0.0
            if abs(norm - 1.0) > 1e-3:
                orientation = normalize_quat(orientation, "BeliefFilter.update orientation")  # raises
            orientation = orientation / norm
        if not (isinstance(confidence, (int, float, np.floating)) and 0.0 <= confidence <= 1.0):
            raise NudgebotError(f"BeliefFilter.update: expected confidence in [0, 1], got {confidence!r}")
        return position, orientation, twist, float(confidence)

    def _standard_normal(self, shape: tuple[int, int]) -> np.ndarray:
        """Standard normal draws (float32) by the Box–Muller transform of the Generator's
        uniforms: exact, and on this hot path several times cheaper than float64 ziggurat."""
        rows, cols = shape
        half = (rows * cols + 1) // 2
        u = self.rng.random((2, half), dtype=np.float32)
        radius = np.sqrt(np.float32(-2.0) * np.log1p(-u[0]))
        angle = np.float32(2.0 * np.pi) * u[1]
        out = np.empty(2 * half, dtype=np.float32)
        np.multiply(radius, np.cos(angle), out=out[:half])
        np.multiply(radius, np.sin(angle), out=out[half:])
        return out[: rows * cols].reshape(shape)

    def _predict(self, c: float) -> None:
        """Zero dynamics plus noise scaled from the table's low (c = 1) to high (c = 0) values."""
        state = self.state
        scales = self._noise_low + np.float32(1.0 - c) * self._noise_span  # (9, 1)
        if self.config.observe_rotation:
            noise = self._standard_normal(state.shape)
            noise *= scales
            state += noise
            quat = state[QUAT]
            quat /= np.sqrt(np.einsum("ij,ij->j", quat, quat))
        else:  # position-only: the orientation and A_o rows carry no information; leave them be
            noise = self._standard_normal((4, state.shape[1]))
            noise[:3] *= scales[POS]
            noise[3] *= scales[A_P]
            state[POS] += noise[:3]
            state[A_P] += noise[3]
        gains = state[A_P:]
        np.maximum(gains, self._gain_low, out=gains)
        np.minimum(gains, self._gain_high, out=gains)

    def _log_likelihood(self, position, orientation, twist, scale: float = 1.0) -> np.ndarray:
        cfg = self.config
        state = self.state
        # predicted linear velocity vᵢ = s A_p,i (p − p*ᵢ); residual v − vᵢ, (3, N)
        residual_v = twist[:3, None] - (scale * state[A_P]) * (position[:, None] - state[POS])
        log_w = np.einsum("ij,ij->j", residual_v, residual_v) * (-1.0 / cfg.sigma_trans_m_s**2)
        if cfg.observe_rotation:
            # q ⊗ q*ᵢ⁻¹ for every particle as one (4, 4) @ (4, N) product, then its rotation vector
            rel = (_left_matrix(orientation) * _CONJ) @ state[QUAT]
            v = rel[1:]
            n = np.sqrt(np.einsum("ij,ij->j", v, v))
            # rotvec = v · 2 atan2(n, |w|) / n · sign(w): short way round; atan2(n, |w|)/n → 1/|w|
            # as n → 0 with no special case, and n = 0 gives exactly 0.
            factor = np.arctan2(n, np.abs(rel[0]))
            factor /= np.maximum(n, 1e-300)
            factor = np.copysign(factor, rel[0])
            factor *= (2.0 * scale) * state[A_O]
            residual_w = twist[3:, None] - factor * v
            log_w -= np.einsum("ij,ij->j", residual_w, residual_w) * (1.0 / cfg.sigma_rot_rad_s**2)
        return log_w

    def _weighted_mean(self, weights: np.ndarray) -> DSAction:
        mean = self.state @ weights  # (9,); the quaternion part is replaced below
        if self.config.observe_rotation:
            orientation = average_quat_columns(self.state[QUAT], weights)
        else:
            orientation, mean[A_O] = self.state[QUAT, 0].copy(), np.mean(self.config.a_rot_range)
        gains = np.array([mean[A_P]] * 3 + [mean[A_O]] * 3)
        return DSAction._trusted(mean[POS].copy(), orientation, gains)

    def _mass(self, state: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """Weight of the particles (state (9, N)) nearest to each candidate: (K,)."""
        cand = self.candidates
        score = self._candidate_norm_sq[:, None] - 2.0 * (cand.position @ state[POS])  # (K, N)
        if self.config.observe_rotation:
            # the argmin of pose_distance_sq: terms constant per particle drop out
            score -= (8.0 * self.config.rotation_weight_m_per_rad**2) * np.abs(cand.orientation @ state[QUAT])
        return np.bincount(np.argmin(score, axis=0), weights=weights, minlength=len(cand.position))

    def _resample(self, weights: np.ndarray, rate: float) -> int:
        """Systematic resampling, then round(rate·N) particles replaced by candidates.

        Resampling: one uniform offset u, pointers (u + j)/N; particle i receives the
        pointers in (Cᵢ₋₁, Cᵢ] of the cumulative weights C, counted in closed form.
        Replenishment: draws uniform over the candidates, into slots that are a
        systematic sample of the ancestor-sorted set, so every ancestor loses
        particles in proportion to its count. Both are one gather from the pool.
        Returns the number of particles replaced.
        """
        n = self.config.particles
        count = int(round(rate * n))
        u = self.rng.random(count + 2)  # resampling offset, slot offset, one per draw
        # pointers at or below each Cᵢ: floor(N Cᵢ − u) + 1 >= 0, at most N (Cᵢ <= 1 up to rounding)
        reached = np.floor(np.cumsum(weights) * n - u[0]).astype(np.intp)
        reached += 1
        np.minimum(reached, n, out=reached)
        reached[-1] = n
        counts = np.empty(n, dtype=np.intp)   # pointers per particle
        counts[0] = reached[0]
        np.subtract(reached[1:], reached[:-1], out=counts[1:])
        gather = self._gather
        gather[:n] = np.repeat(self._ancestors, counts)  # ancestor-sorted
        if count:
            slots = ((u[1] + np.arange(count)) * (n / count)).astype(np.intp)
            k = len(gather) - n
            gather[slots] = n + (u[2:] * k).astype(np.intp)
        self._pool = np.take(self._pool, gather, axis=1)
        self.state = self._pool[:, :n]
        return count

    # -- read-outs -----------------------------------------------------------------------------------
    def effective_sample_size(self) -> float:
        """1 / Σ wᵢ² of the last weighing, in [1, N]."""
        return float(1.0 / np.dot(self.weights, self.weights))
