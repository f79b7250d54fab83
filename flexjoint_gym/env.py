"""``FlexibleJoint-v0``: the single-link flexible-joint arm as a Gymnasium environment."""

from __future__ import annotations

import collections
import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from flexjoint_gym import core
from flexjoint_gym.dynamics import Friction, integrate, integrate_floats
from flexjoint_gym.nonidealities import VelocityMeasurement, actuator_torque, actuator_torque_per_lag, measure
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.reward import reward
from flexjoint_gym.scenarios import KEYWORD_OWNER, Scenario, ScenarioName, resolve_scenario
from flexjoint_gym.validation import check_choice, check_keywords, check_state, constructor_keywords

#: Steps that a reset tabulates; the step extends the tables to _TABLE_GROWTH times the steps reached.
_FIRST_TABLE_STEPS = 128
_TABLE_GROWTH = 4

#: The render modes of the single environment.
RENDER_MODES = ("human", "rgb_array")


class _RenderModes(list):
    """The render modes, as a list in which every value that is not a string is "contained".

    ``gym.make`` checks ``render_mode in render_modes`` and, for a value outside them, calls
    ``render_mode.endswith(...)``: an ``AttributeError`` for ``render_mode=3``. A non-string is
    therefore let through to the constructor, which refuses it by name.
    """

    def __contains__(self, mode: object) -> bool:
        return not isinstance(mode, str) or list.__contains__(self, mode)


def action_to_unit(action: Any) -> float:
    """The scalar action in [−1, 1] (clipped), or ``ValueError`` for a bad action.

    An action is one real number in an array of shape ``(1,)``: bools, strings, complex
    numbers and non-finite values are refused.
    """
    arr = np.asarray(action) if not isinstance(action, (str, bytes)) else np.asarray([action])
    if arr.shape != (1,):
        raise ValueError(f"FlexibleJointEnv.step: action must have shape (1,), got shape {arr.shape}")
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"FlexibleJointEnv.step: action must be a real number, got {arr.tolist()!r} ({arr.dtype})")
    a = float(arr[0])
    if not math.isfinite(a):
        raise ValueError(f"FlexibleJointEnv.step: action must be finite (it is clipped to [-1, 1]), got {a!r}")
    return 1.0 if a > 1.0 else (-1.0 if a < -1.0 else a)


class FlexibleJointEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    A rigid link hangs from a joint and is driven through a torsional spring by a
    motor: the single-link flexible-joint arm of Spong (1987), as in "Sliding mode
    controller design: stability analysis and tracking control for flexible joint
    manipulator". The task is to make the link angle x1 follow a reference xd(t)
    with the motor torque alone, under a bounded disturbance on the motor side.
    The link is two integrators and a spring away from the torque (relative degree
    4), and the joint has a resonance near 2.3 Hz.

    ## Dynamics

    State x = [x1, x2, x3, x4]: link angle [rad] (0 = hanging straight down,
    counter-clockwise positive), link velocity [rad/s], motor angle [rad], motor
    velocity [rad/s]. With torque u [N·m] and disturbance d [rad/s²]::

        x1' = x2
        x2' = −(m g l / I) sin x1 − (k / I)(x1 − x3) − (c_l / I) x2
        x3' = x4
        x4' =  (k / J)(x1 − x3) + u / J − (c_m / J) x4 + d

    Defaults (Table 1): m = 1 kg, k = 100 N·m/rad, l = 1 m, g = 9.8 m/s²,
    I = J = 1 kg·m², c_l = c_m = 0. The sign of the spring term in x4' is that of
    eq. (6.2); the paper's eq. (8.2) misprints it (docs/ERRATA.md item 2). u is held over
    each control period ``dt`` (10 ms) and the state is advanced by ``substeps``
    classical RK4 steps (2); d is evaluated at each RK4 stage's own time.

    ## Disturbances

    d enters the motor acceleration, as in eq. (7), and declares a bound |d| ≤ D
    (``disturbance.bound``): zero, the paper's 0.4 sin 3t (D = 0.4), smooth random
    band-limited noise (D = 0.4 in ``tracking``), a step, or a sum of these.

    ## Non-idealities

    Off by default (docs/model.md, "Non-idealities of a real arm"): Coulomb friction on the
    link and the motor, ``F tanh(v / v_s)`` [N·m] (``link_coulomb_friction``,
    ``motor_coulomb_friction``, ``friction_velocity_scale``); an actuator between the command and
    the torque, ``input_delay`` control periods late (zero torque before) and then
    ``u' = clip((u_c − u) / τ, −R, R)`` (``torque_lag`` τ [s], ``torque_slew_rate`` R [N·m/s]),
    integrated exactly from its closed form at each RK4 stage; encoders of ``encoder_counts``
    counts per revolution, reading ``q floor(x / q)``, q = 2π / counts, with the velocities
    observed as ``"exact"`` or as the ``"backward-difference"`` of the read angles
    (``velocity_measurement``). ``scenario="hardware-like"`` sets them to a Quanser testbed's.
    ``effect_randomization`` draws the frictions, the delay, the lag and the encoders' resolution
    anew at each reset, e.g. ``{"motor_coulomb_friction": [0.0, 7.5], "input_delay": [0, 2],
    "encoder_counts": [1024, 4096]}`` (:class:`~flexjoint_gym.scenarios.EffectRandomization`).

    ## Action Space

    ``Box(-1, 1, (1,), float32)``; the torque is u = max_torque · a [N·m]. Actions
    outside [−1, 1] are clipped; a non-finite action or one of another shape raises
    ``ValueError``.

    | Num | Action            | Min  | Max |
    |-----|-------------------|------|-----|
    | 0   | normalized torque | -1.0 | 1.0 |

    ## Observation Space

    ``Box(low, high, (9,), float32)`` in SI units, unscaled:

    | Num | Observation                    | Bound                          |
    |-----|--------------------------------|--------------------------------|
    | 0   | x1, link angle [rad]           | ± angle_limit                  |
    | 1   | x2, link velocity [rad/s]      | ± velocity_limit               |
    | 2   | x3, motor angle [rad]          | ± angle_limit                  |
    | 3   | x4, motor velocity [rad/s]     | ± velocity_limit               |
    | 4   | xd, reference [rad]            | the reference's bound          |
    | 5-8 | xd', xd'', xd''', xd''''       | the reference's bounds         |

    Entries 0-3 carry ``observation_noise`` (Gaussian, std per state; their bounds
    widen by 5 std); entries 4-8 are exact. This is enough for a model-based
    controller to act from the observation alone.

    ## Rewards

    With e1 = x1 − xd, e2 = x2 − xd', the normalized action a and the previous one a⁻::

        r = −( w_e min(|e1|, c_e)² + w_a min(|e1|, c_e) + w_l ln(1 + min(|e1|, c_e) / ε)
               + w_v min(|e2|, c_v)² + w_u a² + w_Δ (a − a⁻)² )

    so −(w_e c_e² + w_a c_e + w_l ln(1 + c_e/ε) + w_v c_v² + w_u + 4 w_Δ) ≤ r ≤ 0. With
    the defaults (w_e = 1, w_a = 0, w_l = 0, ε = 0.5 mrad, w_v = 0.01, w_u = 0.01,
    w_Δ = 0, c_e = π rad, c_v = 10 rad/s) the minimum is −10.88 and the maximum 0
    (exact tracking with zero torque). The logarithmic term, off by default, pulls
    hardest near zero error (slope w_l / (ε + |e1|)), so that steady-state precision
    weighs in a return as much as a fast transient. The weights are the
    ``reward_weights`` argument (:class:`~flexjoint_gym.RewardWeights`;
    :mod:`flexjoint_gym.reward` has the formula and the worked bounds).

    ## Starting State

    Drawn from the scenario's ``initial_state``: uniform in ±0.05 on every state for
    ``tracking``; [0.3, 0.5, 0.3, 0.5] for the paper's scenarios.

    ## Episode End

    1. Termination: the state becomes non-finite, or |x1| or |x3| exceeds
       ``angle_limit`` (8π rad), or |x2| or |x4| exceeds ``velocity_limit``
       (200 rad/s); ``info["termination"]`` gives the reason, and the observation
       returned is clipped into the observation space, so it is finite.
    2. Truncation: the time reaches ``episode_seconds`` (10 s), whatever ``dt`` is.
       No ``TimeLimit`` wrapper is registered: the limit is the environment's own.

    ## Information

    ``reset`` and ``step`` return ``info`` with ``time`` [s], ``reference``
    (xd and 4 derivatives, a read-only float64 array), ``disturbance`` (d [rad/s²]) and ``state`` (the true state),
    all at the instant of the returned observation; ``step`` adds ``torque``, the u
    [N·m] applied over the step just taken (after clipping): the command, when the actuator has
    a delay, a lag or a slew limit, and then ``applied_torque``, the actuator's torque at the end
    of the step. ``reset`` adds ``params``,
    the randomized parameters drawn for the episode, and with ``effect_randomization``
    ``effects``, the effects drawn for it.

    ## Arguments

    ```python
    import gymnasium as gym
    import flexjoint_gym
    env = gym.make("FlexibleJoint-v0", scenario="paper-regulation", dt=0.001)
    ```

    * ``scenario``: a name (``tracking``, ``paper-regulation``, ``paper-tracking-0.5hz``,
      ``-1hz``, ``-5hz``, ``hardware-like``) or a :class:`~flexjoint_gym.scenarios.Scenario`.
    * ``params``, ``reference``, ``disturbance``, ``dt``, ``substeps``, ``max_torque``,
      ``episode_seconds``, ``initial_state``, ``param_randomization``,
      ``observation_noise``, ``reward_weights``, and the non-idealities
      ``link_coulomb_friction``, ``motor_coulomb_friction``, ``friction_velocity_scale``,
      ``input_delay``, ``torque_lag``, ``torque_slew_rate``, ``encoder_counts``,
      ``velocity_measurement``, ``effect_randomization``: override that field of the scenario.
    * ``render_mode``: ``None``, ``"rgb_array"`` or ``"human"``.

    Any other keyword raises :class:`~flexjoint_gym.validation.UnknownKeywordError` (a
    ``TypeError`` and a ``ValueError``) naming it, with the closest valid one; a bad value raises
    a ``ValueError`` (``TypeError`` for one of the wrong kind) naming the keyword given::

        FlexibleJoint-v0 has no keyword 'dtt'; did you mean 'dt'? The keywords are: scenario, params, ...
        FlexibleJoint-v0 keyword dt=0.1: substeps must be >= 6 for this plant and dt = 0.1 s (...), got 2: ...

    ## Vectorized environment

    ``gym.make_vec("FlexibleJoint-v0", num_envs=N, vectorization_mode="vector_entry_point")``
    builds :class:`~flexjoint_gym.vector_env.FlexibleJointVectorEnv`, which runs the same
    physics on a batch, with per-environment parameter randomization.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": _RenderModes(RENDER_MODES), "render_fps": 100.0}
    _spec = None

    def __init__(
        self,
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
        **unknown: Any,
    ):
        check_keywords(KEYWORD_OWNER, unknown, constructor_keywords(type(self)))
        self.scenario: Scenario = resolve_scenario(scenario, locals())
        self.render_mode = check_choice("FlexibleJointEnv", "render_mode", render_mode, (*RENDER_MODES, None))
        sc = self.scenario
        # frames play in real time (human mode, RecordVideo): one per control period
        self.metadata = {**self.metadata, "render_fps": 1.0 / float(sc.dt)}
        self.params: FlexibleJointParams = sc.params  # the nominal model
        self.dt: float = float(sc.dt)
        self.max_torque: float = float(sc.max_torque)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = core.observation_space(sc)
        self._weights = sc.reward_weights.as_tuple()
        self._stride = 2 * sc.substeps
        self._substeps = sc.substeps
        self._angle_limit = float(sc.angle_limit)
        self._velocity_limit = float(sc.velocity_limit)
        self._h2 = core.half_stage_step(sc.dt, sc.substeps)
        self._grid = sc.disturbance.grid(self._h2, self._stride * sc.n_steps + 1)
        self._gens: core.Generators | None = None
        self._renderer = None
        self._closed = False
        self._x: tuple | None = None
        # the non-idealities (docs/model.md): a step with any of them goes through _integrate_with_effects
        self._effects = sc.has_friction or sc.has_actuator_dynamics or sc.max_input_delay > 0
        self._actuated = sc.has_actuator_dynamics or sc.max_input_delay > 0
        self._lag_drawn = "torque_lag" in sc.effect_randomization  # the lag is then one per episode
        self._fx = core.episode_effects(sc, {})  # this episode's effects
        self._stage_offsets = [j * self._h2 for j in range(self._stride + 1)]

    # -- state ------------------------------------------------------------------------------
    @property
    def spec(self):
        """The ``EnvSpec`` that ``gym.make`` set, with ``max_episode_steps`` = the episode's steps.

        The registration has no step limit (the limit is the environment's own, in seconds); the
        spec reports the steps it makes at this ``dt``, so that ``TimeAwareObservation`` works.
        """
        spec = self._spec
        if spec is not None and spec.max_episode_steps is None:
            return dataclasses.replace(spec, max_episode_steps=self.scenario.n_steps)
        return spec

    @spec.setter
    def spec(self, value) -> None:
        self._spec = value

    @property
    def state(self) -> np.ndarray:
        """The true state [x1, x2, x3, x4] as a float64 ``(4,)`` array (a copy)."""
        if self._x is None:
            raise gym.error.ResetNeeded("call reset() before reading the state")
        return np.array(self._x, dtype=np.float64)

    @property
    def time(self) -> float:
        """Time since the start of the episode [s]."""
        return self._stride * self._k * self._h2

    @property
    def plant_params(self) -> FlexibleJointParams:
        """The parameters of this episode's plant (the nominal ones unless randomized)."""
        return self._episode.params

    # -- Gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._closed = False
        if seed is not None or self._gens is None:
            self._gens = core.spawn_generators(self.np_random)
        sc = self.scenario
        ep = core.draw_episode(sc, self._gens)
        if options and "initial_state" in options:
            owner, name = "FlexibleJointEnv.reset", "options['initial_state']"
            x0 = check_state(owner, name, options["initial_state"])
            core.check_within_limits(owner, name, x0, sc)
            ep = ep._replace(x0=x0)
        self._episode = ep
        self._coeffs = ep.params.coefficients()
        self._n_steps = sc.n_steps
        self._table_steps = -1  # nothing tabulated yet: the tables start with the first steps
        self._tabulate(min(_FIRST_TABLE_STEPS, self._n_steps))
        self._x = tuple(float(v) for v in ep.x0)
        self._k = 0
        self._a_prev = 0.0
        self._u = 0.0
        self._fx = fx = core.episode_effects(sc, ep.drawn_effects)
        self._torque = 0.0  # the actuator's torque [N·m], and the commands on their way to it
        self._commands = collections.deque([0.0] * fx.input_delay)
        self._read = None  # the encoders' previous reading
        self._friction = None
        if sc.has_friction:
            f = (fx.link_coulomb_friction, fx.motor_coulomb_friction, sc.friction_velocity_scale)
            self._friction = Friction.of(ep.params, *f)
        obs, info = self._observe_with_info()
        info["params"] = dict(ep.drawn_params)
        if sc.effect_randomization:
            info["effects"] = dict(ep.drawn_effects)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        if self._x is None:
            raise gym.error.ResetNeeded(
                "FlexibleJointEnv.step: the environment is closed; call reset() to start a new episode"
                if self._closed
                else "call reset() before step()"
            )
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
            a = action.item()  # a Python float (or int, for an integer array)
            if not -1.0 <= a <= 1.0:  # out of range, or NaN: clip, or raise
                a = action_to_unit(action)
        else:
            a = action_to_unit(action)
        u = self.max_torque * a
        k = self._k
        if k >= self._table_steps:  # the tables grow: to the time limit in chunks, then by doubling
            self._tabulate(min(_TABLE_GROWTH * k, self._n_steps) if k < self._n_steps else 2 * k + 1)
        if self._effects:
            x = self._integrate_with_effects(u, k)
        else:
            try:
                x = integrate_floats(self._x, u, self._d, self.dt, self._substeps, self._coeffs, self._stride * k)
            except ValueError:  # math.sin of an infinity: an overflow, finished in numpy as the vector env does
                x = self._integrate_in_numpy(u, k)
        self._x = x
        self._k = k = k + 1
        self._u = u
        x1, x2, x3, x4 = x
        r = reward(x1 - self._xd[k], x2 - self._xd1[k], a, self._a_prev, self._weights)
        self._a_prev = a
        lim, vlim = self._angle_limit, self._velocity_limit  # core.within_limits, written out (hot path)
        terminated = not (abs(x1) <= lim and abs(x3) <= lim and abs(x2) <= vlim and abs(x4) <= vlim)
        if terminated:  # the state may be beyond float32: its observation is clipped below
            with np.errstate(over="ignore", invalid="ignore"):
                obs, info = self._observe_with_info()
        else:
            obs, info = self._observe_with_info()
        info["torque"] = u
        if self._actuated:
            info["applied_torque"] = self._torque
        if terminated:
            info["termination"] = core.termination_reason(info["state"])
            obs = core.clip_observation(obs, self.observation_space)
            if not math.isfinite(r):
                r = self.scenario.reward_weights.lower_bound
        if self.render_mode is not None and self.render_mode == "human":
            self.render()
        return obs, r, terminated, k >= self._n_steps, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human' to gym.make"
            )
            return None
        if self._renderer is None:
            from flexjoint_gym.rendering import Renderer

            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        return self._renderer.render(self.state, self._xd[self._k], self._u, self.max_torque, self.time)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._x = None  # a step after close raises; reset starts afresh
        self._closed = True

    # -- internals --------------------------------------------------------------------------
    def _integrate_in_numpy(self, u: float, k: int) -> tuple:
        """The step of :meth:`step` with numpy scalars: infinities and NaNs propagate instead of raising."""
        first = self._stride * k
        state = tuple(np.float64(v) for v in self._x)
        d = [np.float64(v) for v in self._d[first : first + self._stride + 1]]
        with np.errstate(all="ignore"):
            x = integrate(state, u, d, self.dt, self._substeps, self._coeffs, np.sin, self._coeffs.damped)
        return tuple(float(v) for v in x)

    def _integrate_with_effects(self, u: float, k: int) -> tuple:
        """The step of :meth:`step` through the actuator (delay, lag, slew limit) and with friction.

        In numpy scalars, as the vector env computes each copy (``numpy.tanh`` and ``numpy.exp``
        are not ``math``'s to the last bit).
        """
        sc = self.scenario
        if self._commands:  # the command that reaches the actuator now: the one of input_delay steps ago
            self._commands.append(u)
            u = self._commands.popleft()
        stages = None
        if self._lag_drawn:  # one lag per episode, 0 included: as the vector env computes its copies
            lag, rate = np.float64(self._fx.torque_lag), sc.torque_slew_rate
            stages = [actuator_torque_per_lag(np.float64(self._torque), u, s, lag, rate) for s in self._stage_offsets]
            self._torque = float(stages[-1])
        elif sc.has_actuator_dynamics:
            lag, rate = sc.torque_lag, sc.torque_slew_rate
            stages = [actuator_torque(np.float64(self._torque), u, s, lag, rate) for s in self._stage_offsets]
            self._torque = float(stages[-1])
        else:
            self._torque = u
        first = self._stride * k
        state = tuple(np.float64(v) for v in self._x)
        d = [np.float64(v) for v in self._d[first : first + self._stride + 1]]
        coeffs = self._coeffs
        with np.errstate(all="ignore"):
            x = integrate(state, u, d, self.dt, self._substeps, coeffs, np.sin, coeffs.damped, self._friction, stages)
        return tuple(float(v) for v in x)

    def _measured(self, k: int) -> tuple:
        """The sensors' reading of the state at step ``k`` (:func:`~flexjoint_gym.nonidealities.measure`)."""
        sc = self.scenario
        x1, x2, x3, x4 = (np.float64(v) for v in self._x)
        if self._episode.noise is not None:  # the noise is drawn in float32 and added in float64
            n1, n2, n3, n4 = (np.float64(v) for v in self._episode.noise[k])
            x1, x2, x3, x4 = x1 + n1, x2 + n2, x3 + n3, x4 + n4
        backward = sc.velocity_measurement is VelocityMeasurement.BACKWARD_DIFFERENCE
        with np.errstate(invalid="ignore", over="ignore"):
            state, self._read = measure((x1, x3), (x2, x4), self._read, self._fx.encoder_counts, self.dt, backward)
        return state

    def _tabulate(self, n_steps: int) -> None:
        """Extend the tables to steps 0 .. n_steps: the reference at each step time, d at each stage time.

        A reset tabulates the first steps only and the step extends the tables when it reaches
        their end, so that an episode that ends early never computes the rest. Every value is
        computed as a whole-episode table would compute it (elementwise in the step index).
        """
        sc, ep = self.scenario, self._episode
        first = self._table_steps + 1  # the first step not yet tabulated
        stride = self._stride
        start = stride * first - (stride - 1) if first else 0  # stages after the tabulated ones
        stop = stride * n_steps + 1
        d = np.broadcast_to(self._grid.rows(ep.disturbance_theta, start, stop), (stop - start,)).tolist()
        times = np.arange(stride * first, stop, stride) * self._h2
        ref = np.broadcast_to(sc.reference.evaluate(ep.reference_theta, times), (n_steps + 1 - first, 5))
        if first:
            self._d.extend(d)
            self._ref_rows = np.concatenate([self._ref_rows, ref])
            self._xd.extend(ref[:, 0].tolist())
            self._xd1.extend(ref[:, 1].tolist())
        else:
            self._d = d
            self._ref_rows = np.array(ref, dtype=np.float64)
            self._xd, self._xd1 = self._ref_rows[:, 0].tolist(), self._ref_rows[:, 1].tolist()  # the reward's
        self._ref_rows.flags.writeable = False  # info["reference"]: read-only rows of it
        # the observations: row k is returned at step k, its state entries filled in then (a
        # fresh row each step, so no observation is ever reused or overwritten; an extension
        # makes a new array, leaving the rows already returned alone)
        self._obs_rows = np.zeros((n_steps + 1, 9), np.float32)
        self._obs_rows[:, 4:] = self._ref_rows
        self._table_steps = n_steps
        if ep.noise is not None and len(ep.noise) < n_steps + 1:  # stepping past the time limit
            extra = self._gens.noise.standard_normal((n_steps + 1 - len(ep.noise), 4)) * sc.observation_noise
            self._episode = ep._replace(noise=np.concatenate([ep.noise, extra.astype(np.float32)]))

    def _observe_with_info(self) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation and the info at the current instant, from one float64 vector."""
        k = self._k
        x = self._x
        info = {
            "time": self._stride * k * self._h2,
            "reference": self._ref_rows[k],
            "disturbance": self._d[self._stride * k],
            "state": np.array(x),
        }
        obs = self._obs_rows[k]
        if self.scenario.has_sensors:
            obs[:4] = self._measured(k)
            return np.clip(obs, self.observation_space.low, self.observation_space.high), info
        obs[0], obs[1], obs[2], obs[3] = x
        if self._episode.noise is None:
            return obs, info
        obs[:4] += self._episode.noise[k]
        return np.clip(obs, self.observation_space.low, self.observation_space.high), info

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state
