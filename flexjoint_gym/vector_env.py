"""A native batched ``VectorEnv`` of ``FlexibleJoint-v0``.

It runs N copies of the plant with the same functions as the single environment
(:func:`flexjoint_gym.dynamics.integrate`, :func:`flexjoint_gym.reward.reward`,
:mod:`flexjoint_gym.core`), on ``(N,)`` arrays. Each copy has its own random
streams, seeded as ``SyncVectorEnv`` seeds its copies (``seed + i``), so that the
vector environment equals N single environments step for step, autoreset included.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from flexjoint_gym import core
from flexjoint_gym.dynamics import Friction, integrate
from flexjoint_gym.enums import ChoiceEnum
from flexjoint_gym.nonidealities import VelocityMeasurement, actuator_torque, actuator_torque_per_lag, measure
from flexjoint_gym.params import FlexibleJointParams, PlantCoefficients
from flexjoint_gym.reward import reward
from flexjoint_gym.scenarios import KEYWORD_OWNER, Scenario, ScenarioName, resolve_scenario
from flexjoint_gym.validation import (
    check_array,
    check_choice,
    check_count,
    check_keywords,
    check_state,
    constructor_keywords,
)


class Backend(ChoiceEnum):
    """The array library a vector env steps its copies with."""

    NUMPY = "numpy"
    TORCH = "torch"


class FlexibleJointVectorEnv(VectorEnv):
    """N flexible-joint arms stepped as one batch.

    The arguments are those of :class:`~flexjoint_gym.env.FlexibleJointEnv`, plus
    ``num_envs``. Observations are ``(N, 9)`` float32, actions ``(N, 1)`` in [−1, 1].
    Autoreset follows Gymnasium's ``NEXT_STEP`` mode: the step after an episode ends
    resets that copy, ignores its action and returns its first observation with a
    reward of 0. ``info`` is a dict of arrays with ``_key`` masks, as ``SyncVectorEnv``
    builds it; its ``state``, ``reference`` and ``disturbance`` are read-only. With
    ``param_randomization`` each copy draws its own plant at each reset, and with
    ``effect_randomization`` its own frictions, delay, lag and encoders (per-copy arrays).
    ``max_episode_steps`` (which ``gym.make_vec`` passes when a spec defines it) sets
    the episode length in steps; by default it is ``episode_seconds / dt``.

    It equals ``gym.make_vec(..., vectorization_mode="sync")`` in everything, bit for bit:
    observations, rewards, terminations, truncations, every ``info`` key with its mask (masked-out
    entries hold zeros, or None for ``termination``), ``final_obs`` (an object array) and
    ``final_info`` in ``SAME_STEP`` mode, and the frames of ``render()`` (a tuple).
    ``reset(options={"initial_state": x0})`` starts every copy at ``x0`` (4 numbers, or one row
    of 4 per copy). ``render_fps`` is ``1 / dt``.

    ``backend="torch"`` builds the torch backend instead,
    :class:`~flexjoint_gym.torch_vector_env.FlexibleJointTorchVectorEnv` (a subclass), which also
    takes ``device``, ``dtype``, ``tensors`` and ``compile``; ``backend="numpy"`` (the default) is
    this class, which takes neither ``device`` nor ``dtype``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100.0, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __new__(cls, *args: Any, backend: str | Backend = Backend.NUMPY, **kwargs: Any):
        torch_backend = Backend.coerce(backend, "FlexibleJointVectorEnv", "backend") is Backend.TORCH
        if torch_backend and cls is FlexibleJointVectorEnv:
            from flexjoint_gym.torch_vector_env import FlexibleJointTorchVectorEnv

            return super().__new__(FlexibleJointTorchVectorEnv)
        return super().__new__(cls)

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | ScenarioName | Scenario = ScenarioName.TRACKING,
        *,
        params: FlexibleJointParams | None = None,
        reference: Any = None,
        disturbance: Any = None,
        dt: float | None = None,
        substeps: int | None = None,
        max_torque: float | None = None,
        episode_seconds: float | None = None,
        initial_state: Any = None,
        param_randomization: Any = None,
        observation_noise: Any = None,
        reward_weights: Any = None,
        link_coulomb_friction: float | None = None,
        motor_coulomb_friction: float | None = None,
        friction_velocity_scale: float | None = None,
        input_delay: int | None = None,
        torque_lag: float | None = None,
        torque_slew_rate: float | None = None,
        encoder_counts: int | None = None,
        velocity_measurement: str | VelocityMeasurement | None = None,
        effect_randomization: Any = None,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        backend: str | Backend = Backend.NUMPY,
        device: Any = None,
        dtype: Any = None,
        **unknown: Any,
    ):
        owner = "FlexibleJointVectorEnv"
        check_keywords(KEYWORD_OWNER, unknown, constructor_keywords(type(self)))
        Backend.coerce(backend, owner, "backend")
        for name, value in (("device", device), ("dtype", dtype)):
            if value is not None:
                raise ValueError(f"{owner}.{name} is an option of backend='torch', got {name}={value!r} with numpy")
        num_envs = check_count(owner, "num_envs", num_envs)
        sc = resolve_scenario(scenario, locals())
        if type(self).step is not FlexibleJointVectorEnv.step:  # a backend with its own step: the torch one
            _refuse_nonidealities(sc, scenario, locals())
        if max_episode_steps is not None:
            steps = check_count(owner, "max_episode_steps", max_episode_steps)
            sc = sc.with_overrides(episode_seconds=steps * sc.dt)
        check_choice(owner, "render_mode", render_mode, ("rgb_array", None))
        # an AutoresetMode or its value; DISABLED is not supported
        mode = autoreset_mode.value if isinstance(autoreset_mode, AutoresetMode) else autoreset_mode
        modes = (AutoresetMode.NEXT_STEP.value, AutoresetMode.SAME_STEP.value)
        self.autoreset_mode = AutoresetMode(check_choice(owner, "autoreset_mode", mode, modes))
        # frames play in real time: one per control period
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode, "render_fps": 1.0 / float(sc.dt)}
        _check_memory(owner, num_envs, sc)
        self.scenario = sc
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.params = sc.params
        self.dt = float(sc.dt)
        self.max_torque = float(sc.max_torque)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = core.observation_space(sc)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._weights = sc.reward_weights.as_tuple()
        self._stride = 2 * sc.substeps
        self._h2 = core.half_stage_step(sc.dt, sc.substeps)
        self._offsets = np.arange(1, self._stride + 1)[:, None]  # the stages after the first
        self._grid = sc.disturbance.grid(self._h2, self._stride * sc.n_steps + 1)
        self._n_steps = sc.n_steps
        self._randomized = bool(sc.param_randomization)
        self._actuated = sc.has_actuator_dynamics or sc.max_input_delay > 0
        drawn = sc.effect_randomization
        self._drawn_effects = drawn
        self._lag_drawn = "torque_lag" in drawn
        self._delay_drawn = "input_delay" in drawn
        self._counts_drawn = "encoder_counts" in drawn
        self._friction_drawn = "link_coulomb_friction" in drawn or "motor_coulomb_friction" in drawn
        self._stage_offsets = [j * self._h2 for j in range(self._stride + 1)]
        self._gens: list[core.Generators | None] = [None] * self.num_envs
        self._renderer = None
        self._x: np.ndarray | None = None

    @property
    def state(self) -> np.ndarray:
        """The true states of the copies, a float64 ``(N, 4)`` array (a copy)."""
        if self._x is None:
            raise RuntimeError("call reset() before reading the state")
        return self._x.T.copy()

    # -- Gymnasium API ----------------------------------------------------------------------
    def _reseed(self, seed: int | list[int | None] | None) -> None:
        """Seed the copies as ``SyncVectorEnv`` does (``seed + i``, or one seed per copy); a copy
        without a seed continues its streams. Every backend's ``reset`` starts here."""
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"{type(self).__name__}.reset: seed must be an int or {n} seeds, got {len(seeds)}")
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        for i, s in enumerate(seeds):
            if s is not None or self._gens[i] is None:
                self._gens[i] = core.spawn_generators(seeding.np_random(s)[0])

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        x0 = self._option_initial_state(options)
        self._reseed(seed)
        sc = self.scenario
        self._x = np.zeros((4, n))
        self._k = np.zeros(n, dtype=np.int64)
        self._a_prev = np.zeros(n)
        self._u = np.zeros(n)
        self._d_now = np.zeros(n)
        # Per-copy parameters in column-major order: each parameter's column is contiguous,
        # as the per-step arithmetic and the disturbance's contraction want it.
        first_ref = sc.reference.prepare(sc.reference.sample(np.random.default_rng(0)))
        self._ref_prepared = np.zeros((n, first_ref.shape[-1]), order="F")
        self._dist_theta = np.zeros((n, sc.disturbance.n_params), order="F")
        # Randomization is relative, so a damping that is zero stays zero: whether the integrator
        # needs the damping terms is decided here, once, for every episode of every copy.
        coeffs = sc.params.coefficients()
        self._damped = coeffs.damped
        self._coeffs = PlantCoefficients(*(np.full(n, c) for c in coeffs)) if self._randomized else coeffs
        self._noise = np.zeros((n, self._n_steps + 1, 4), np.float32) if sc.has_noise else None
        self._drawn = [{} for _ in range(n)]
        self._autoreset = np.zeros(n, dtype=bool)
        self._initial_state = x0
        self._reset_nonidealities(n)
        everyone = np.arange(n)
        self._reset_envs(everyone)
        all_true = np.ones(n, dtype=bool)
        info = self._info(self._reference())
        info.update(self._params_info(everyone, all_true))
        return self._observe(), info

    def step(self, actions):
        if self._x is None:
            raise RuntimeError(
                "FlexibleJointVectorEnv.step: the environment is closed; call reset() first"
                if self.closed
                else "call reset() before step()"
            )
        n = self.num_envs
        a = self._actions(actions)
        u = self.max_torque * a
        sc = self.scenario
        d = self._disturbance_at_stages()
        with np.errstate(invalid="ignore", over="ignore"):
            command, stages = self._actuator(u)
            x, fr = tuple(self._x), self._friction
            x = integrate(x, command, d, self.dt, sc.substeps, self._coeffs, np.sin, self._damped, fr, stages)
            self._x = np.stack(x)
            self._k += 1
            ref = self._reference()
            r = reward(x[0] - ref[:, 0], x[1] - ref[:, 1], a, self._a_prev, self._weights, np.minimum)
            within = core.within_limits(*x, sc.angle_limit, sc.velocity_limit)
            self._d_now = d[-1]
            self._a_prev = a
            self._u = u
            terminated = ~within
            truncated = self._k >= self._n_steps
            obs = self._observe(ref)  # a runaway state may be beyond float32: clipped below
        done = np.flatnonzero(terminated)
        if done.size:
            obs[done] = core.clip_observation(obs[done], self.single_observation_space)
            r = np.where(np.isfinite(r), r, sc.reward_weights.lower_bound)
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            # Copies whose episode ended on the previous step start anew now; their action is ignored.
            restart = self._autoreset
            stepped = ~restart
            terminated &= stepped
            truncated &= stepped
            r[restart] = 0.0
            idx = np.flatnonzero(restart)
            if idx.size:
                ref = self._restart(idx, obs, ref)
            info = self._info(ref, u, stepped, terminated)
            info.update(self._params_info(idx, restart))
            self._autoreset = terminated | truncated
            return obs, r, terminated, truncated, info
        # SAME_STEP: the final observation and info move to info["final_obs"] and info["final_info"].
        ended = terminated | truncated
        idx = np.flatnonzero(ended)
        if not idx.size:
            return obs, r, terminated, truncated, self._info(ref, u, np.ones(n, dtype=bool), terminated)
        final_obs = _final_observations(obs, idx)
        final_info = _masked(self._info(ref, u, np.ones(n, dtype=bool), terminated), ended)
        ref = self._restart(idx, obs, ref)
        info = self._info(ref, u, ~ended, np.zeros(n, dtype=bool))
        info.update(self._params_info(idx, ended))
        info["final_obs"], info["_final_obs"] = final_obs, ended.copy()
        info["final_info"], info["_final_info"] = final_info, ended.copy()
        return obs, r, terminated, truncated, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per copy, as a tuple (as ``SyncVectorEnv`` returns them), with the time text."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from flexjoint_gym.rendering import Renderer

            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        ref = self._reference()
        times = (self._stride * self._k) * self._h2
        return tuple(
            self._renderer.render(self._x[:, i], ref[i, 0], self._u[i], self.max_torque, float(times[i]))
            for i in range(self.num_envs)
        )

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._x = None  # a step after close raises

    # -- internals --------------------------------------------------------------------------
    def _option_initial_state(self, options: dict[str, Any] | None) -> np.ndarray | None:
        """``options["initial_state"]`` as an ``(N, 4)`` array (4 numbers serve every copy), or None."""
        if not options or "initial_state" not in options:
            return None
        value = options["initial_state"]
        name = "options['initial_state']"
        if np.ndim(value) == 2:
            x0 = check_array("FlexibleJointVectorEnv.reset", name, value, (self.num_envs, 4), what="rows (x1..x4)")
        else:
            x0 = np.broadcast_to(check_state("FlexibleJointVectorEnv.reset", name, value), (self.num_envs, 4))
        core.check_within_limits("FlexibleJointVectorEnv.reset", name, x0, self.scenario)
        return x0

    def _actions(self, actions) -> np.ndarray:
        """The actions as float64 ``(N,)`` clipped to [−1, 1], or ValueError for a bad batch."""
        n = self.num_envs
        act = np.asarray(actions)
        if act.shape != (n, 1):
            raise ValueError(f"FlexibleJointVectorEnv.step: actions must have shape ({n}, 1), got shape {act.shape}")
        if act.dtype.kind not in "fiu":
            raise ValueError(
                f"FlexibleJointVectorEnv.step: actions must be real numbers, got dtype {act.dtype} "
                "(a complex action is not clipped into a real one)"
            )
        a = act[:, 0].astype(np.float64)
        # One sum finds a NaN or an infinity (an overflow of finite values only costs the full check).
        if not math.isfinite(a.sum()) and not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"FlexibleJointVectorEnv.step: actions must be finite, got non-finite ones in envs {bad}")
        np.minimum(a, 1.0, out=a)
        np.maximum(a, -1.0, out=a)
        return a

    def _restart(self, idx: np.ndarray, obs: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """Reset the copies ``idx``, writing their first observation into ``obs``; the reference with their rows."""
        self._reset_envs(idx)
        ref = np.array(ref.T).T  # a writable copy, made in ref's own layout (the (5, N) rows of the step)
        ref[idx] = self._reference(idx)
        obs[idx] = self._observe(ref[idx], idx)
        return ref

    def _reset_envs(self, idx: np.ndarray) -> None:
        sc = self.scenario
        ep = core.draw_episodes(sc, [self._gens[i] for i in idx])
        self._x[:, idx] = (ep.x0 if self._initial_state is None else self._initial_state[idx]).T
        self._ref_prepared[idx] = sc.reference.prepare(ep.reference_theta)
        self._dist_theta[idx] = ep.disturbance_theta
        if self._randomized:
            used = len(self._coeffs) if self._damped else 4  # an undamped plant's dampings stay 0
            for i, params in zip(idx, ep.params, strict=True):
                for c, value in zip(self._coeffs[:used], params.coefficients()[:used], strict=True):
                    c[i] = value
        if self._noise is not None:
            self._noise[idx] = ep.noise
        for i, drawn in zip(idx, ep.drawn_params, strict=True):
            self._drawn[i] = drawn
        if self._drawn_effects:
            self._set_effects(idx, ep)
        self._k[idx] = 0
        self._a_prev[idx] = 0.0
        self._u[idx] = 0.0
        self._torque[idx] = 0.0
        if self._commands is not None:
            self._commands[:, idx] = 0.0
        if self._read is not None:
            self._read[:, idx] = np.nan  # a fresh reading: its velocity estimate is 0
        if (self._randomized or self._friction_drawn) and self._friction is not None:
            for i, params in zip(idx, ep.params, strict=True):
                link, motor = self._friction_at[:, i]
                fr = Friction.of(params, link, motor, self._friction_levels[2])
                self._friction.link[i], self._friction.motor[i] = fr.link, fr.motor
        if not self._d_now.flags.writeable:
            self._d_now = self._d_now.copy()
        self._d_now[idx] = self._grid.at(self._dist_theta[idx], np.zeros(len(idx), dtype=np.int64))

    def _reset_nonidealities(self, n: int) -> None:
        """The actuator's torque, the delayed commands, the encoders' readings and the friction, for ``n`` copies.

        With ``effect_randomization``, each drawn effect is a per-copy array, set at each copy's reset
        (:meth:`_set_effects`): the delays ``(N,)`` with a ring of ``max_input_delay + 1`` commands,
        the lags, the encoders' counts and the Coulomb levels ``(2, N)``.
        """
        sc = self.scenario
        self._torque = np.zeros(n)
        if self._delay_drawn:
            self._delays = np.full(n, sc.input_delay, dtype=np.int64)
            self._commands = np.zeros((sc.max_input_delay + 1, n))
        else:
            self._commands = np.zeros((sc.input_delay, n)) if sc.input_delay else None
        self._lags = np.full(n, sc.torque_lag) if self._lag_drawn else None
        self._counts = np.full(n, sc.encoder_counts, dtype=np.int64) if self._counts_drawn else None
        self._read = np.full((2, n), np.nan) if sc.has_sensors else None
        self._friction = None
        self._friction_levels = (sc.link_coulomb_friction, sc.motor_coulomb_friction, sc.friction_velocity_scale)
        self._friction_at = np.tile(np.array(self._friction_levels[:2])[:, None], (1, n))  # (F_l, F_m) per copy
        self._effects_info = [{} for _ in range(n)]
        if sc.has_friction:
            fr = Friction.of(sc.params, *self._friction_levels)
            if self._randomized or self._friction_drawn:  # one column per copy, set at each copy's reset
                fr = fr._replace(link=np.full(n, fr.link), motor=np.full(n, fr.motor))
            self._friction = fr

    def _set_effects(self, idx: np.ndarray, ep: core.EpisodeDraws) -> None:
        """The drawn effects of the copies ``idx`` into their per-copy arrays (the friction's coefficients
        follow in :meth:`_reset_envs`, with the copies' plants)."""
        sc = self.scenario
        for i, drawn in zip(idx, ep.drawn_effects, strict=True):
            fx = core.episode_effects(sc, drawn)
            self._effects_info[i] = drawn
            if self._delay_drawn:
                self._delays[i] = fx.input_delay
            if self._lag_drawn:
                self._lags[i] = fx.torque_lag
            if self._counts_drawn:
                self._counts[i] = fx.encoder_counts
            self._friction_at[:, i] = fx.link_coulomb_friction, fx.motor_coulomb_friction

    def _actuator(self, u: np.ndarray) -> tuple:
        """The command that reaches the actuator at this step, and the torque at the stage times (or None: held).

        Each copy's command is the one of ``input_delay`` of its steps ago (a ring of commands indexed
        by the copy's step count); the lag and the slew limit are their closed form
        (:func:`~flexjoint_gym.nonidealities.actuator_torque`).
        """
        sc = self.scenario
        if self._delay_drawn:  # a ring of max_input_delay + 1 commands: write this one, read d_i steps back
            every, size = np.arange(self.num_envs), self._commands.shape[0]
            self._commands[self._k % size, every] = u
            u = self._commands[(self._k - self._delays) % size, every]
        elif self._commands is not None:
            slot, every = self._k % sc.input_delay, np.arange(self.num_envs)
            delayed = self._commands[slot, every]
            self._commands[slot, every] = u
            u = delayed
        if not sc.has_actuator_dynamics:
            self._torque = u
            return u, None
        lag, rate = sc.torque_lag, sc.torque_slew_rate
        if self._lag_drawn:
            stages = [actuator_torque_per_lag(self._torque, u, s, self._lags, rate) for s in self._stage_offsets]
        else:
            stages = [actuator_torque(self._torque, u, s, lag, rate) for s in self._stage_offsets]
        self._torque = np.array(stages[-1], dtype=float)
        return u, stages

    def _measured(self, x: np.ndarray, k: np.ndarray, which: np.ndarray) -> np.ndarray:
        """The sensors' reading ``(4, M)`` of the copies ``which`` at their steps ``k`` (states ``x``, ``(4, M)``)."""
        sc = self.scenario
        if self._noise is not None:  # drawn in float32, added in float64 as the single env does
            x = x + self._noise[which, np.minimum(k, self._n_steps)].T.astype(np.float64)
        backward = sc.velocity_measurement is VelocityMeasurement.BACKWARD_DIFFERENCE
        previous = (self._read[0, which], self._read[1, which])
        counts = sc.encoder_counts if self._counts is None else self._counts[which]
        with np.errstate(invalid="ignore", over="ignore"):
            state, read = measure((x[0], x[2]), (x[1], x[3]), previous, counts, self.dt, backward)
        self._read[0, which], self._read[1, which] = read
        return np.stack(np.broadcast_arrays(*state))

    def _disturbance_at_stages(self) -> list[np.ndarray]:
        """d at the 2S + 1 stage times of the step each copy is at: a list of ``(N,)`` arrays.

        Stage 0 is the last stage of the previous step (or the reset's d(0)). The copies at the
        most common step share their grid rows; the others are looked up one by one. Both give
        the same bits (:meth:`~flexjoint_gym.disturbances.Disturbance.grid`).
        """
        grid, theta, stride = self._grid, self._dist_theta, self._stride
        # A copy at the limit restarts at this step and ignores its d: it reads the last step's
        # (which the grid tabulates), not stages beyond the episode that would be computed.
        k = np.minimum(self._k, self._n_steps - 1)
        k0 = int(k[0])
        if k0 == k.min() == k.max():
            new = grid.rows(theta, stride * k0 + 1, stride * k0 + stride + 1)
        else:
            counts = np.bincount(k)
            common = int(counts.argmax())
            if 2 * counts[common] >= self.num_envs:
                new = np.array(grid.rows(theta, stride * common + 1, stride * common + stride + 1))
                others = np.flatnonzero(k != common)
                new[:, others] = grid.at(theta[others], stride * k[others] + self._offsets)
            else:
                new = grid.at(theta, stride * k + self._offsets)
        return [self._d_now, *np.broadcast_to(new, (stride, self.num_envs))]

    def _reference(self, idx: np.ndarray | None = None) -> np.ndarray:
        """The reference rows ``(N, 5)`` (or those of the copies ``idx``) at the copies' current times."""
        prepared, k = (self._ref_prepared, self._k) if idx is None else (self._ref_prepared[idx], self._k[idx])
        t = (self._stride * k) * self._h2
        return np.broadcast_to(self.scenario.reference.evaluate_prepared(prepared, t), (len(k), 5))

    def _observe(self, ref: np.ndarray | None = None, idx: np.ndarray | None = None) -> np.ndarray:
        """The observations ``(N, 9)`` (or those of the copies ``idx``), float32."""
        x, k = (self._x, self._k) if idx is None else (self._x[:, idx], self._k[idx])
        if ref is None:
            ref = self._reference(idx)
        # Filled row by row as (9, N), whose rows are contiguous like those of the state and the
        # reference, and returned as its (N, 9) transpose: the copies run 3x faster.
        rows = np.empty((9, len(k)), dtype=np.float32)
        rows[4:] = ref.T
        obs = rows.T
        if self._read is not None:  # the sensors: encoder readings, velocity estimates
            rows[:4] = self._measured(x, k, np.arange(self.num_envs) if idx is None else idx)
            np.clip(obs, self.single_observation_space.low, self.single_observation_space.high, out=obs)
            return obs
        rows[:4] = x
        if self._noise is not None:  # added in float32, as the single environment does
            which = np.arange(self.num_envs) if idx is None else idx
            obs[:, :4] += self._noise[which, np.minimum(k, self._n_steps)]
            np.clip(obs, self.single_observation_space.low, self.single_observation_space.high, out=obs)
        return obs

    def _info(
        self,
        ref: np.ndarray,
        u: np.ndarray | None = None,
        stepped: np.ndarray | None = None,
        terminated: np.ndarray | None = None,
    ) -> dict:
        """The vector info at the current instant, keyed and masked as ``SyncVectorEnv`` builds it.

        Every copy reports ``time``, ``reference``, ``disturbance`` and ``state``; the copies in
        ``stepped`` report ``torque``; those in ``terminated`` the ``termination`` reason. A key
        that no copy reports is absent, and masked-out entries hold 0 (None for the reasons).
        """
        n = self.num_envs
        t = (self._stride * self._k) * self._h2
        # Read-only views of arrays made for this step (the next step makes new ones), so no copy is needed.
        info = {
            "time": t,
            "reference": _read_only(ref),
            "disturbance": _read_only(self._d_now),
            "state": _read_only(self._x.T),
        }
        info.update({"_" + key: np.ones(n, dtype=bool) for key in list(info)})
        if stepped is not None and stepped.any():
            info["torque"], info["_torque"] = np.where(stepped, u, 0.0), stepped.copy()
            if self._actuated:
                info["applied_torque"], info["_applied_torque"] = np.where(stepped, self._torque, 0.0), stepped.copy()
        if terminated is not None and terminated.any():
            reasons = np.full(n, None, dtype=object)
            ended = np.flatnonzero(terminated)
            finite = np.isfinite(self._x[:, ended]).all(axis=0)
            reasons[ended] = _REASONS[(~finite).astype(np.intp)]  # core.termination_reason of each state
            info["termination"], info["_termination"] = reasons, terminated.copy()
        return info

    def backend_kwargs(self) -> dict[str, Any]:
        """The keywords that rebuild this backend with the same scenario (none: numpy is the default)."""
        return {}

    def _params_info(self, idx: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
        """``params`` of the copies that were reset (``idx``, ``mask``): empty when nothing is randomized."""
        if not idx.size:
            return {}
        values: dict[str, np.ndarray] = {}
        for name, _ in self.scenario.param_randomization.relative:
            column = np.zeros(self.num_envs)
            column[idx] = [self._drawn[i][name] for i in idx]
            values[name], values["_" + name] = column, mask.copy()
        info = {"params": values, "_params": mask.copy()}
        if self._drawn_effects:  # as SyncVectorEnv batches them: ints as int64, floats as float64
            effects: dict[str, np.ndarray] = {}
            for name, _ in self._drawn_effects.ranges:
                column = np.zeros(self.num_envs, dtype=type(self._effects_info[idx[0]][name]))
                column[idx] = [self._effects_info[i][name] for i in idx]
                effects[name], effects["_" + name] = column, mask.copy()
            info["effects"], info["_effects"] = effects, mask.copy()
        return info


def _refuse_nonidealities(sc: Scenario, scenario: Any, arguments: dict[str, Any]) -> None:
    """ValueError naming the first non-ideality ``sc`` enables: the torch backend models none of them."""
    enabled = sc.nonidealities()
    if not enabled:
        return
    given = [name for name in enabled if arguments.get(name) is not None]
    if given:
        name = given[0]
        what = f"{KEYWORD_OWNER} keyword {name}={arguments[name]!r}"
    else:
        name = next(iter(enabled))
        label = getattr(scenario, "value", scenario)
        what = f"{KEYWORD_OWNER} keyword scenario={label!r} (its {name}={enabled[name]!r})"
    raise ValueError(
        f"{what}: the torch backend does not model the non-idealities ({', '.join(enabled)}); "
        f'backend="numpy" (the default) supports them'
    )


def _check_memory(owner: str, num_envs: int, sc: Scenario) -> None:
    """Refuse a batch whose per-copy arrays (and noise tables) would not fit in MAX_BATCH_BYTES."""
    per_copy = (
        _BYTES_PER_COPY
        + (16 * (sc.n_steps + 1) if sc.has_noise else 0)
        + 8 * (sc.max_input_delay + ("input_delay" in sc.effect_randomization))
    )
    if num_envs * per_copy <= MAX_BATCH_BYTES:
        return
    raise ValueError(
        f"{owner}.num_envs must be <= {MAX_BATCH_BYTES // per_copy} for this scenario (the copies' arrays must "
        f"fit in {MAX_BATCH_BYTES / 2**30:g} GiB, {per_copy} bytes per copy), got {num_envs}, which would take "
        f"{num_envs * per_copy / 2**30:.3g} GiB"
    )


#: core.termination_reason of a finite state (0) and of a non-finite one (1).
_REASONS = np.array([core.TerminationReason.RUNAWAY, core.TerminationReason.NON_FINITE], dtype=object)

#: The memory a vector env's per-copy arrays may take.
MAX_BATCH_BYTES = 8 * 2**30
#: Bytes per copy of the state, parameters and per-step temporaries (an upper estimate).
_BYTES_PER_COPY = 2048


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view


def _final_observations(obs: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``info["final_obs"]`` under ``SAME_STEP``: an object array of the copies, a copy of ``obs[i]``
    for each ended copy i in ``idx``, None for the others (as ``SyncVectorEnv`` builds it)."""
    out = np.full(len(obs), None, dtype=object)
    for i in idx:
        out[i] = obs[i].copy()
    return out


def _masked(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """A vector info dict restricted to the copies in ``mask``, as ``SyncVectorEnv`` would build it.

    Entries outside ``mask`` hold 0 (None in object arrays); a key that no copy in ``mask``
    reports is dropped.
    """
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        keep = info["_" + key] & mask
        if not keep.any():
            continue
        if isinstance(value, dict):
            out[key] = _masked(value, mask)
        else:
            array = np.full(value.shape, None, dtype=object) if value.dtype == object else np.zeros_like(value)
            array[keep] = value[keep]
            out[key] = array
        out["_" + key] = keep
    return out
