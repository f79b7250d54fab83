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
from flexjoint_gym.dynamics import integrate
from flexjoint_gym.params import FlexibleJointParams, PlantCoefficients
from flexjoint_gym.reward import reward
from flexjoint_gym.scenarios import Scenario, ScenarioName, resolve_scenario
from flexjoint_gym.validation import check_choice, check_count


class FlexibleJointVectorEnv(VectorEnv):
    """N flexible-joint arms stepped as one batch.

    The arguments are those of :class:`~flexjoint_gym.env.FlexibleJointEnv`, plus
    ``num_envs``. Observations are ``(N, 9)`` float32, actions ``(N, 1)`` in [−1, 1].
    Autoreset follows Gymnasium's ``NEXT_STEP`` mode: the step after an episode ends
    resets that copy, ignores its action and returns its first observation with a
    reward of 0. ``info`` is a dict of arrays with ``_key`` masks, as ``SyncVectorEnv``
    builds it; its ``state``, ``reference`` and ``disturbance`` are read-only. With
    ``param_randomization`` each copy draws its own plant at each reset.
    ``max_episode_steps`` (which ``gym.make_vec`` passes when a spec defines it) sets
    the episode length in steps; by default it is ``episode_seconds / dt``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50, "autoreset_mode": AutoresetMode.NEXT_STEP}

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
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ):
        owner = "FlexibleJointVectorEnv"
        num_envs = check_count(owner, "num_envs", num_envs)
        sc = resolve_scenario(scenario, locals())
        if max_episode_steps is not None:
            steps = check_count(owner, "max_episode_steps", max_episode_steps)
            sc = sc.with_overrides(episode_seconds=steps * sc.dt)
        check_choice(owner, "render_mode", render_mode, ("rgb_array", None))
        # an AutoresetMode or its value; DISABLED is not supported
        mode = autoreset_mode.value if isinstance(autoreset_mode, AutoresetMode) else autoreset_mode
        modes = (AutoresetMode.NEXT_STEP.value, AutoresetMode.SAME_STEP.value)
        self.autoreset_mode = AutoresetMode(check_choice(owner, "autoreset_mode", mode, modes))
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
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
        self._offsets = np.arange(self._stride + 1)[:, None]
        self._n_steps = sc.n_steps
        self._randomized = bool(sc.param_randomization)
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
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"FlexibleJointVectorEnv.reset: seed must be an int or {n} seeds, got {len(seeds)}")
        if seed is not None:
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        for i, s in enumerate(seeds):
            if s is not None or self._gens[i] is None:
                self._gens[i] = core.spawn_generators(seeding.np_random(s)[0])
        sc = self.scenario
        self._x = np.zeros((4, n))
        self._k = np.zeros(n, dtype=np.int64)
        self._a_prev = np.zeros(n)
        self._u = np.zeros(n)
        # Per-copy parameters in column-major order: each parameter's column is contiguous,
        # as the per-step arithmetic and the disturbance's matrix product want it.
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
        self._reset_envs(np.arange(n))
        info = self._info(np.ones(n, dtype=bool))
        info.update(self._params_info(np.ones(n, dtype=bool)))
        return self._observe(), info

    def step(self, actions):
        if self._x is None:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        act = np.asarray(actions)
        if act.shape != (n, 1):
            raise ValueError(f"FlexibleJointVectorEnv.step: actions must have shape ({n}, 1), got shape {act.shape}")
        a = act[:, 0].astype(np.float64)
        # One sum finds a NaN or an infinity (an overflow of finite values only costs the full check).
        if not math.isfinite(a.sum()) and not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"FlexibleJointVectorEnv.step: actions must be finite, got non-finite ones in envs {bad}")
        np.minimum(a, 1.0, out=a)
        np.maximum(a, -1.0, out=a)
        u = self.max_torque * a
        sc = self.scenario
        d = self._disturbance_at_stages()
        with np.errstate(invalid="ignore", over="ignore"):
            x = integrate(tuple(self._x), u, d, self.dt, sc.substeps, self._coeffs, np.sin, self._damped)
            self._x = np.stack(x)
            self._k += 1
            ref = self._reference()
            r = reward(x[0] - ref[:, 0], x[1] - ref[:, 1], a, self._a_prev, self._weights, np.minimum)
            within = core.within_limits(*x, sc.angle_limit, sc.velocity_limit)
        self._a_prev = a
        self._u = u
        terminated = ~within
        truncated = self._k >= self._n_steps
        obs = self._observe(ref)
        done = np.flatnonzero(terminated)
        if done.size:
            obs[done] = core.clip_observation(obs[done], self.single_observation_space)
            r = np.where(np.isfinite(r), r, sc.reward_weights.lower_bound)
        stepped = ~self._autoreset
        info = self._info(stepped, ref, d[-1])
        info["torque"], info["_torque"] = np.where(stepped, u, 0.0), stepped
        if done.size:
            reasons = np.full(n, None, dtype=object)
            for i in done:
                reasons[i] = core.termination_reason(self._x[:, i])
            info["termination"], info["_termination"] = reasons, terminated & stepped
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            # Copies whose episode ended on the previous step start anew now; their action is ignored.
            restart = self._autoreset.copy()
            if restart.any():
                self._restart(restart, obs, info)
                r[restart] = 0.0
                terminated[restart] = False
                truncated[restart] = False
            self._autoreset = terminated | truncated
        else:  # SAME_STEP: the final observation and info move to info["final_obs"] and info["final_info"].
            restart = terminated | truncated
            if restart.any():
                info["final_obs"], info["_final_obs"] = obs.copy(), restart.copy()
                info["final_info"], info["_final_info"] = _masked(info, restart), restart.copy()
                self._restart(restart, obs, info)
        return obs, r, terminated, truncated, info

    def _restart(self, mask: np.ndarray, obs: np.ndarray, info: dict[str, Any]) -> None:
        """Reset the copies in ``mask``, writing their first observation and reset info in place."""
        self._reset_envs(np.flatnonzero(mask))
        obs[mask] = self._observe()[mask]
        for key, value in self._info(mask).items():
            if key.startswith("_"):
                info[key] = info[key] | mask
            else:
                info[key] = np.where(mask.reshape((-1,) + (1,) * (value.ndim - 1)), value, info[key])
        for key in ("torque", "termination"):
            if "_" + key in info:
                info["_" + key] = info["_" + key] & ~mask
        info.update(self._params_info(mask))

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from flexjoint_gym.rendering import Renderer

            self._renderer = Renderer(self.render_mode, fps=self.metadata["render_fps"])
        ref = self._reference()
        return [
            self._renderer.render(self._x[:, i], ref[i, 0], self._u[i], self.max_torque) for i in range(self.num_envs)
        ]

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- internals --------------------------------------------------------------------------
    def _reset_envs(self, idx: np.ndarray) -> None:
        sc = self.scenario
        ep = core.draw_episodes(sc, [self._gens[i] for i in idx])
        self._x[:, idx] = ep.x0.T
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
        self._k[idx] = 0
        self._a_prev[idx] = 0.0
        self._u[idx] = 0.0

    def _disturbance_at_stages(self) -> np.ndarray:
        """d at the 2S + 1 stage times of the step each copy is at, shape ``(2S + 1, N)``.

        Copies at the same step share their stage times; each group of them is evaluated
        with times of shape ``(2S + 1, 1)``, which a disturbance may exploit (the random
        multi-sine computes its sines once per group).
        """
        k, dist, theta = self._k, self.scenario.disturbance, self._dist_theta
        shape = (self._stride + 1, self.num_envs)
        if k.min() == k.max():
            return np.broadcast_to(dist.evaluate(theta, (self._stride * k[0] + self._offsets) * self._h2), shape)
        groups = np.unique(k)
        if len(groups) > 16:
            return dist.evaluate(theta, (self._stride * k + self._offsets) * self._h2)
        d = np.empty(shape)
        for step in groups:
            members = k == step
            d[:, members] = dist.evaluate(theta[members], (self._stride * step + self._offsets) * self._h2)
        return d

    def _reference(self) -> np.ndarray:
        t = (self._stride * self._k) * self._h2
        return np.broadcast_to(self.scenario.reference.evaluate_prepared(self._ref_prepared, t), (self.num_envs, 5))

    def _observe(self, ref: np.ndarray | None = None) -> np.ndarray:
        if ref is None:
            ref = self._reference()
        # Filled row by row as (9, N), whose rows are contiguous like those of the state and the
        # reference, and returned as its (N, 9) transpose: the copies run 3x faster.
        rows = np.empty((9, self.num_envs), dtype=np.float32)
        rows[:4] = self._x
        rows[4:] = ref.T
        obs = rows.T
        if self._noise is not None:  # added in float32, as the single environment does
            obs[:, :4] += self._noise[np.arange(self.num_envs), np.minimum(self._k, self._n_steps)]
            np.clip(obs, self.single_observation_space.low, self.single_observation_space.high, out=obs)
        return obs

    def _info(self, mask: np.ndarray, ref: np.ndarray | None = None, d_now: np.ndarray | None = None) -> dict:
        """The vector info at the current instant; ``ref`` and ``d_now`` are reused when given."""
        if ref is None:
            ref = self._reference()
        t = (self._stride * self._k) * self._h2
        d0 = self.scenario.disturbance.evaluate(self._dist_theta, t) if d_now is None else d_now
        # Read-only views of arrays made for this step (a restart replaces its entries, see
        # _restart, and the next step makes new ones), so no copy is needed.
        info = {
            "time": t,
            "reference": ref,
            "disturbance": np.broadcast_to(d0, (self.num_envs,)),
            "state": _read_only(self._x.T),
        }
        info.update({"_" + key: mask.copy() for key in list(info)})
        return info

    def _params_info(self, mask: np.ndarray) -> dict[str, Any]:
        if not self._randomized:
            return {}
        names = [name for name, _ in self.scenario.param_randomization.relative]
        values = {name: np.array([self._drawn[i].get(name, 0.0) for i in range(self.num_envs)]) for name in names}
        values.update({"_" + name: mask.copy() for name in names})
        return {"params": values, "_params": mask.copy()}


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view


def _masked(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """A copy of a vector info dict restricted to the copies in ``mask``."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            out[key] = value & mask
        elif isinstance(value, dict):
            out[key] = _masked(value, mask)
        else:
            out[key] = value.copy()
    return out
