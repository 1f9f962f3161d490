"""Particle filter over DS parameters (paper §II-C, §II-E; docs/design.md "Foundations").

Each particle is a DS action ``(p*, q*, A_p, A_o)``. One update, given the
current end-effector pose, the measured twist and the confidence ``c``:

1. predict: zero dynamics plus Gaussian noise whose scale moves from the
   table's low value (c = 1) to its high value (c = 0) — read as one window of
   a bank of normals drawn at construction (:func:`nudgebot.belief.kernels.noise_window`);
2. weigh: ``log wᵢ = −‖v − vᵢ‖²/σ_v² − ‖ω − ωᵢ‖²/σ_ω²`` with ``ẋᵢ = Aᵢ d(x, x*ᵢ)``,
   normalised in log space (no underflow, no NaN);
3. estimate: weighted mean (Markley's quaternion average), posterior mass per
   dictionary action, effective sample size;
4. systematic resampling of a fraction ``c`` of the particles; the other ``r = 1 − c``
   are fresh ones spread evenly over the valid DS actions (the candidates).

Configured with ``observe_rotation=False`` the same filter estimates which
object a person's hand approaches from hand velocities (3,).

An update is three compiled passes over the particles (:mod:`nudgebot.belief.compiled`): predict
and weigh, the weighted moments, the resampling; the random draws are the filter's generator's. The
numpy forms of steps 1, 2 and 4 (:meth:`BeliefFilter.predict`, :func:`nudgebot.belief.kernels.twist_log_likelihood`,
:meth:`BeliefFilter.resample`) are the reference they are tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nudgebot._checks import positive_fields
from nudgebot.belief import compiled
from nudgebot.belief.estimate import BeliefEstimate
from nudgebot.belief.kernels import (
    A_O,
    A_P,
    ONE,
    POS,
    QUAT,
    STATE_ROWS,
    noise_bank,
    noise_window,
)
from nudgebot.ds import A_POS_RANGE, A_ROT_RANGE, ROTATION_WEIGHT_M_PER_RAD, DSAction, DSActionSet, rotation_term_scale
from nudgebot.errors import NudgebotError
from nudgebot.geometry import POWER_SQUARINGS, normalize_quat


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
    rotation_weight_m_per_rad: float = ROTATION_WEIGHT_M_PER_RAD  # nudgebot.ds

    def __post_init__(self) -> None:
        if not isinstance(self.particles, int) or self.particles < 2:
            raise NudgebotError(f"BeliefConfig.particles: expected an integer >= 2, got {self.particles!r}")
        positive_fields(self, "sigma_trans_m_s", "sigma_rot_rad_s", "rotation_weight_m_per_rad")
        for name in ("noise_goal_pos_m", "noise_goal_rot_rad", "noise_a_pos", "noise_a_rot"):
            low, high = getattr(self, name)
            if not (0 <= low <= high and math.isfinite(high)):
                raise NudgebotError(f"BeliefConfig.{name}: expected 0 <= low <= high, got {(low, high)}")
        for name in ("a_pos_range", "a_rot_range"):
            low, high = getattr(self, name)
            if not (low < high < 0):
                raise NudgebotError(f"BeliefConfig.{name}: expected low < high < 0, got {(low, high)}")


# Rows of the particle state (10, N) (POS, QUAT, A_P, A_O, ONE from nudgebot.belief.kernels): attractor
# position, attractor quaternion, A_p, A_o, and ones. Row-major by quantity keeps every
# per-quantity operation on contiguous memory.
MAX_ABS_POSITION_M = 1e3
MAX_ABS_VELOCITY = 1e3
_ONES4 = np.ones(4)


def _within(values: list[float], bound: float) -> bool:
    """Every value finite and within ±bound (a loop: cheaper than all() over a generator)."""
    for v in values:
        if not -bound <= v <= bound:
            return False
    return True


def validate_observation(config: BeliefConfig, position, orientation, twist, confidence, velocity_scale):
    """The checked, float64 form of one observation for a filter with ``config`` (see
    :meth:`BeliefFilter.update`): (position (3,), unit orientation (4,) or None, twist, c, scale).

    Finite and physically plausible: larger values are sensor faults, and would overflow.
    Plain-Python checks: on (3,)-sized inputs they cost less than numpy reductions.
    """
    position = np.asarray(position, dtype=float)
    twist = np.asarray(twist, dtype=float)
    twist_size = 6 if config.observe_rotation else 3
    # abs(v) <= bound for each value: NaN fails it wherever it sits (max() would skip a NaN after a number)
    if position.shape != (3,) or not _within(position.tolist(), MAX_ABS_POSITION_M):
        raise NudgebotError(f"BeliefFilter.update: expected a finite position (3,) within "
                            f"±{MAX_ABS_POSITION_M:g} m, got {position.tolist()}")
    if twist.shape != (twist_size,) or not _within(twist.tolist(), MAX_ABS_VELOCITY):
        raise NudgebotError(f"BeliefFilter.update: expected a finite observed velocity ({twist_size},) "
                            f"within ±{MAX_ABS_VELOCITY:g} m/s, rad/s, got {twist.tolist()}")
    if config.observe_rotation:
        orientation = np.asarray(orientation, dtype=float)
        norm = math.hypot(*orientation.tolist()) if orientation.shape == (4,) else 0.0  # NaN or inf if not finite
        if not abs(norm - 1.0) <= 1e-3:  # not a finite unit quaternion: normalize_quat raises, naming why
            normalize_quat(orientation, "BeliefFilter.update orientation")
        orientation = orientation / norm
    else:
        orientation = None
    if not (isinstance(confidence, (int, float, np.floating)) and 0.0 <= confidence <= 1.0):
        raise NudgebotError(f"BeliefFilter.update: expected confidence in [0, 1], got {confidence!r}")
    if not (isinstance(velocity_scale, (int, float, np.floating)) and 0.0 <= velocity_scale <= 1.0):
        raise NudgebotError(f"BeliefFilter.update: expected velocity_scale in [0, 1], got {velocity_scale!r}")
    return position, orientation, twist, float(confidence), float(velocity_scale)


class BeliefFilter:
    """The particle filter. State: ``state`` (10, N) = [p* (3) m, q* (4) wxyz, A_p, A_o 1/s, 1], world.

    The last row is constant 1: the likelihood's affine terms ride in its one product.

    ``state`` is C-contiguous: numpy runs about three times slower on a strided view
    of the same shape. Resampling is one gather of the survivors; replenishment
    appends a window of the candidates repeated in turn.
    """

    def __init__(self, config: BeliefConfig, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise NudgebotError("BeliefFilter: expected an explicit numpy.random.Generator")
        self.config = config
        self.rng = rng
        n = config.particles
        self.state = np.zeros((STATE_ROWS, n))
        self._candidate_columns = np.zeros((STATE_ROWS, 0))  # (10, K) the candidates as particle columns
        # k of pose_distance_sq's rotation term, for the mass read-out (None: positions only)
        self._rotation_scale = (rotation_term_scale(config.rotation_weight_m_per_rad) if config.observe_rotation
                                else None)
        self._candidate_cycle = np.zeros((STATE_ROWS, 0))    # (10, N + K), see set_candidates
        self.state[ONE] = 1.0
        self.state[QUAT] = np.array([[1.0], [0.0], [0.0], [0.0]])
        self.state[A_P] = np.mean(config.a_pos_range)
        self.state[A_O] = np.mean(config.a_rot_range)
        self._forget_weights()
        self._ancestors = np.arange(n)       # (N,) columns of the particles, for np.repeat
        self._running = np.zeros(n + 1)      # (N + 1,) 0, then the resampling's running sum
        self.candidates: DSActionSet | None = None
        self._last: BeliefEstimate | None = None
        pairs = np.array([config.noise_goal_pos_m] * 3 + [config.noise_goal_rot_rad] * 4
                         + [config.noise_a_pos, config.noise_a_rot])  # (9, 2) low, high
        # Isotropic 4-D noise of std σ/2 on q, renormalised, is to first order a rotation by
        # δθ ~ N(0, σ² I₃) (its tangent part): one addition instead of a quaternion product.
        pairs[QUAT] *= 0.5
        if not config.observe_rotation:  # position-only: noise on p* and A_p alone
            pairs = pairs[[0, 1, 2, A_P]]
        # the scales as diagonal matrices (9, 9), or (4, 4) position-only: one BLAS product scales the
        # window, where numpy's (9, 1) broadcast multiply runs at a third of its plain speed
        self._noise_low = np.diag(pairs[:, 0])
        self._noise_span = np.diag(pairs[:, 1] - pairs[:, 0])
        self._scales, self._scales_c = self._noise_low, 1.0  # the scales at confidence _scales_c
        self._noise = np.empty((pairs.shape[0], n))           # (9, N), or (4, N): one update's noise
        # (2, N) the gain rows' bounds: A_p, A_o, each repeated per particle
        self._gain_low = np.repeat([[config.a_pos_range[0]], [config.a_rot_range[0]]], n, axis=1)
        self._gain_high = np.repeat([[config.a_pos_range[1]], [config.a_rot_range[1]]], n, axis=1)
        self._noise_bank = noise_bank(rng, self._noise.size)  # (L,) standard normals
        # the compiled update's (nudgebot.belief.compiled): the stds per noise row, the gain bounds, buffers
        self._scale_rows = np.diag(self._scales).copy()
        self._gain_bounds = (np.array([config.a_pos_range[0], config.a_rot_range[0]]),
                             np.array([config.a_pos_range[1], config.a_rot_range[1]]))
        self._log_w = np.empty(n)
        self._a_rot_default = float(np.mean(config.a_rot_range))  # the estimate's A_o, position only
        self._sums, self._scatter = np.empty(STATE_ROWS), np.empty((4, 4))

    @property
    def particles(self) -> np.ndarray:
        """(N, 9) view of the particles, one row per particle (without the ones)."""
        return self.state[:ONE].T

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
        k = position.shape[0]
        columns = np.empty((STATE_ROWS, k))
        columns[ONE] = 1.0
        columns[POS], columns[QUAT] = position.T, orientation.T
        columns[A_P] = np.clip(np.asarray(candidates.a_pos, dtype=float), *self.config.a_pos_range)
        columns[A_O] = np.clip(np.asarray(candidates.a_rot, dtype=float), *self.config.a_rot_range)
        self._cycle_index = np.arange(self.config.particles + k) % k
        self._install_candidates(columns, position, orientation)

    def move_candidates(self, position: np.ndarray) -> None:
        """:meth:`set_candidates` with the current candidates' orientations and gains at new positions (K, 3)
        m world, the same K: the hand-intent filter's objects as they move (no quaternion or gain to check)."""
        position = np.asarray(position, dtype=float)
        columns = self._candidate_columns
        if self.candidates is None or position.shape != (columns.shape[1], 3) or not np.isfinite(position).all():
            raise NudgebotError("BeliefFilter.move_candidates: expected finite positions (K, 3) of the K candidates set")
        columns = columns.copy()
        columns[POS] = position.T
        self._install_candidates(columns, position, columns[QUAT].T)

    def _install_candidates(self, columns: np.ndarray, position: np.ndarray, orientation: np.ndarray) -> None:
        """columns (10, K): the candidates as particle columns; position (K, 3), orientation (K, 4) unit."""
        k = columns.shape[1]
        self.candidates = DSActionSet(columns[POS].T, columns[QUAT].T, columns[A_P], columns[A_O])
        self._candidate_columns = columns
        # (10, N + K): the candidates repeated in turn; any N consecutive columns from a start < K
        # hold each candidate ⌊N/K⌋ or ⌈N/K⌉ times (the replenishment's source)
        self._candidate_cycle = columns.take(self._cycle_index, axis=1)
        # (10, K), or (10, 2K) observing rotation: the particles' state times these columns gives, per
        # particle and candidate, |c|² − 2 c·p* (the squared distance less the particle's own |p*|², which
        # the argmin over candidates ignores), then the quaternion products q_c·q*: one product for the bins
        rows = np.zeros((2 * k if self.config.observe_rotation else k, STATE_ROWS))
        rows[:k, POS] = -2.0 * position
        rows[:k, ONE] = np.einsum("ij,ij->i", position, position)
        if self.config.observe_rotation:
            rows[k:, QUAT] = orientation
        self._mass_columns = rows.T.copy()  # C-contiguous: state.T @ it is (N, ·) C-contiguous, for argmin

    def reset_to(self, action: DSAction) -> None:
        """A new planner action replaces every particle (paper §II-C)."""
        self.state[POS] = action.position[:, None]
        self.state[QUAT] = action.orientation[:, None]
        self.state[A_P] = np.clip(action.a_pos, *self.config.a_pos_range)
        self.state[A_O] = np.clip(action.a_rot, *self.config.a_rot_range)
        self._forget_weights()
        self._last = None

    def _forget_weights(self) -> None:
        """Equal weights. The last weighing is kept as (N,) weights summing to ``_total``, and their
        normalised form once read (:attr:`weights`)."""
        n = self.config.particles
        self._raw_weights, self._total, self._weights = np.full(n, 1.0 / n), 1.0, None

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
        return self.update_validated(*validate_observation(self.config, position, orientation, twist, confidence,
                                                           velocity_scale))

    def update_validated(self, position: np.ndarray, orientation: np.ndarray | None, twist: np.ndarray,
                         c: float, velocity_scale: float) -> BeliefEstimate:
        """:meth:`update` for an observation known to be valid: checked by :func:`validate_observation`
        (a :class:`~nudgebot.belief.worker.BeliefWorker` checks it before it leaves its process), or
        the session's own simulator state, valid by construction."""
        if self.candidates is None:
            raise NudgebotError("BeliefFilter.update: call set_candidates() with the valid DS actions first")
        cfg, rotation = self.config, orientation is not None
        if c != self._scales_c:  # c often repeats (1 while nobody pushes)
            self._scales = self._noise_low + (1.0 - c) * self._noise_span
            self._scale_rows, self._scales_c = np.diag(self._scales).copy(), c
        n = cfg.particles
        # the draws in the order predict and resample make them: the noise window's offset, the pointers', the start's
        fraction, (u_pointers, u_start) = self.rng.random(), self.rng.random(2).tolist()
        window = noise_window(self._noise_bank, fraction, self._noise.size)
        raw, log_w = np.empty(n), self._log_w  # raw: kept by the estimate
        sums, scatter = self._sums, self._scatter
        count = int(round((1.0 - c) * n))
        weighed, pool = self.state, np.empty_like(self.state)
        ess = compiled.update_pass(weighed, window, self._scale_rows, *self._gain_bounds, rotation, position,
                                   orientation if rotation else position, twist, velocity_scale, cfg.sigma_trans_m_s,
                                   cfg.sigma_rot_rad_s, n - count, u_pointers, self._candidate_cycle,
                                   int(u_start * self._candidate_columns.shape[1]), log_w, raw, sums, scatter, pool)
        total = float(sums[ONE])
        self._raw_weights, self._total, self._weights = raw, total, None
        self.state = pool  # a new pool; ``weighed`` stays as it was
        packed = np.empty(13)  # the estimate's DSAction.packed: p* (3), q* (4), gains (6)
        compiled.mean_action_into(sums, scatter, orientation if rotation else weighed[QUAT, 0].copy(), rotation,
                                  POWER_SQUARINGS, self._a_rot_default, packed)
        estimate_action = DSAction._trusted(packed[:3], packed[3:7], packed[7:], packed)
        # the candidates too: the mass bins are this update's, whatever set_candidates does before it is read
        self._last = BeliefEstimate(estimate_action, ess, 1.0 - c, count,
                                    (weighed, raw, total, self._mass_columns, self._rotation_scale))
        return self._last

    @property
    def weights(self) -> np.ndarray:
        """(N,) the normalised weights of the last weighing (sum 1; made on first read)."""
        if self._weights is None:
            self._weights = self._raw_weights / self._total
        return self._weights

    @property
    def last(self) -> BeliefEstimate | None:
        """The estimate of the last update (None right after a reset)."""
        return self._last

    def particle_sample(self, max_particles: int) -> np.ndarray:
        """(M, 3) m world positions of every k-th particle, M ≤ ``max_particles`` (for viewers)."""
        step = max(1, -(-self.config.particles // max(1, max_particles)))
        return self.state[POS, ::step].T.copy()

    def close(self) -> None:
        """Nothing to release; the same call stops a :class:`~nudgebot.belief.worker.BeliefWorker`'s process."""

    @property
    def candidate_columns(self) -> np.ndarray:
        """(10, K) the candidates as particle columns (parameters, then a row of ones), as set_candidates made them."""
        return self._candidate_columns

    def predict(self, c: float) -> None:
        """Step 1 of :meth:`update`, on its own, in numpy (the reference of the compiled update's first pass):
        zero dynamics plus noise scaled from the table's low (c = 1) to high (c = 0) values."""
        state, cfg = self.state, self.config
        if c != self._scales_c:  # c often repeats (1 while nobody pushes)
            self._scales = self._noise_low + (1.0 - c) * self._noise_span
            self._scales_c = c
        scales = self._scales  # (9, 9) diagonal, or (4, 4) position-only
        noise = self._noise
        window = noise_window(self._noise_bank, self.rng.random(), noise.size)
        np.matmul(scales, window.reshape(noise.shape), out=noise)
        if cfg.observe_rotation:
            state[:ONE] += noise  # the ones row stays
            quat, squares = state[QUAT], noise[QUAT]  # the noise is spent: its rows are scratch
            norms = _ONES4.dot(np.square(quat, out=squares))  # (N,) squared column norms
            quat /= np.sqrt(norms, out=norms)[None, :]  # (1, N): a faster broadcast than (N,)
        else:  # position-only: the orientation and A_o rows carry no information; leave them be
            state[POS] += noise[:3]
            state[A_P] += noise[3]
        gains = state[A_P:A_O + 1]  # (2, N): against same-shape bounds, a third of the cost of row-wise calls
        np.maximum(gains, self._gain_low, out=gains)
        np.minimum(gains, self._gain_high, out=gains)

    def resample(self, weights: np.ndarray, rate: float, total: float = 1.0) -> int:
        """Step 4 of :meth:`update`, on its own, in numpy (the reference of the compiled resampling) (weights (N,) summing to ``total``): systematic resampling of N − m particles, then m = round(rate·N) fresh ones from the candidates.

        Resampling: one uniform offset u, pointers (u + j)/(N − m); particle i receives the
        pointers in (Cᵢ₋₁, Cᵢ] of the cumulative weights C, counted in closed form, so every
        particle keeps ⌊(N − m) wᵢ⌋ or ⌈(N − m) wᵢ⌉ copies: each ancestor loses particles in
        proportion to its share. Replenishment: the m fresh particles are spread evenly over
        the K candidates, a window of the candidates repeated in turn at a random start, so
        each gets ⌊m/K⌋ or ⌈m/K⌉ (uniform over the candidates, stratified: no candidate is
        left out by chance). ``weights`` (N,) sum to ``total``. Returns m.
        """
        n = self.config.particles
        count = int(round(rate * n))
        kept = n - count
        u_pointers, u_start = self.rng.random(2).tolist()
        # pointers at or below each Cᵢ: floor((N − m) Cᵢ + 1 − u) >= 1, at most N − m (Cᵢ <= 1 up
        # to rounding); the constant rides on the first term of the running sum
        running = self._running  # [0] stays 0, so the counts are one difference
        np.multiply(weights, kept / total, out=running[1:])
        running[1] += 1.0 - u_pointers
        np.add.accumulate(running[1:], out=running[1:])
        reached = running.astype(np.intp)  # non-negative: truncation floors
        reached[-1] = kept  # C_N = 1 up to rounding: the last pointer is always reached
        counts = reached[1:] - reached[:-1]  # (N,) pointers per particle
        try:
            ancestors = self._ancestors.repeat(counts)  # (N − m,) sorted: the counts sum to N − m
        except ValueError:  # a negative count: rounding put an earlier Cᵢ above 1 (needs u < ~1e-13)
            np.minimum(reached, kept, out=reached)
            ancestors = self._ancestors.repeat(reached[1:] - reached[:-1])
        survivors = self.state.take(ancestors, axis=1)  # (10, N − m) ancestor-sorted
        if count:
            start = int(u_start * self._candidate_columns.shape[1])
            survivors = np.concatenate((survivors, self._candidate_cycle[:, start:start + count]), axis=1)
        self.state = survivors
        return count

    # -- read-outs -----------------------------------------------------------------------------------
    def effective_sample_size(self) -> float:
        """1 / Σ wᵢ² of the last weighing (normalised weights), in [1, N]."""
        raw = self._raw_weights
        return self._total * self._total / float(raw.dot(raw))
