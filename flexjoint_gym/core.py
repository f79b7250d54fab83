"""The parts of an episode shared by the single and the vector environment.

Both environments are thin shells over these functions and over
:mod:`flexjoint_gym.dynamics` and :mod:`flexjoint_gym.reward`, so that a vector
environment of N copies computes exactly what N single environments compute.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum
from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from flexjoint_gym import observation
from flexjoint_gym.nonidealities import VelocityMeasurement
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.scenarios import MAX_BOUND, Scenario


class TerminationReason(str, Enum):
    """Why an episode terminated, reported as ``info["termination"]``."""

    NON_FINITE = "non-finite state"
    RUNAWAY = "runaway state"


class Generators(NamedTuple):
    """One random stream per random component of an episode."""

    initial_state: np.random.Generator
    reference: np.random.Generator
    disturbance: np.random.Generator
    params: np.random.Generator
    noise: np.random.Generator
    effects: np.random.Generator  #: the last child: the streams before it are those of fewer children


def spawn_generators(np_random: np.random.Generator) -> Generators:
    """Child generators for each component, spawned from the environment's ``np_random``.

    Called when the environment is seeded; later resets continue the children's streams,
    which is Gymnasium's semantics for ``reset()`` without a seed. Child i of a
    ``SeedSequence`` does not depend on how many are spawned, so a component added at the end
    leaves every other stream as it was.
    """
    seed = np.random.SeedSequence(int(np_random.integers(0, 2**63 - 1)))
    return Generators(*(np.random.default_rng(child) for child in seed.spawn(len(Generators._fields))))


class EpisodeDraw(NamedTuple):
    """The random choices that fix one episode."""

    x0: np.ndarray  # (4,) initial state
    reference_theta: np.ndarray  # the reference's parameters
    disturbance_theta: np.ndarray  # the disturbance's parameters
    params: FlexibleJointParams  # the plant of this episode
    drawn_params: dict[str, float]  # the randomized fields and their values
    noise: np.ndarray | None  # (n_steps + 1, 4) observation noise, float32, or None
    drawn_effects: dict[str, float | int]  # the randomized effects and their values


class EpisodeDraws(NamedTuple):
    """The random choices that fix a batch of episodes, one row per copy."""

    x0: np.ndarray  # (M, 4) initial states
    reference_theta: np.ndarray  # (M, reference.n_params)
    disturbance_theta: np.ndarray  # (M, disturbance.n_params)
    params: tuple[FlexibleJointParams, ...]  # the plant of each episode
    drawn_params: tuple[dict[str, float], ...]  # the randomized fields and their values
    noise: np.ndarray | None  # (M, n_steps + 1, 4) observation noise, float32, or None
    drawn_effects: tuple[dict[str, float | int], ...]  # the randomized effects and their values


def draw_episodes(scenario: Scenario, gens: Sequence[Generators]) -> EpisodeDraws:
    """Draw the episodes of a batch of copies, each from its own :class:`Generators`.

    Row i is what :func:`draw_episode` draws from ``gens[i]``, bit for bit: the samplers draw
    each copy's raw uniforms from its own streams and transform the batch at once
    (``sample_many``), so that resetting thousands of copies costs little more than their
    draws.
    """
    m = len(gens)
    if scenario.param_randomization:
        drawn = tuple(scenario.param_randomization.sample(scenario.params, g.params) for g in gens)
        params = tuple(scenario.params.replace(**d) for d in drawn)
    else:
        drawn, params = ({},) * m, (scenario.params,) * m
    noise = None
    if scenario.has_noise:
        std = np.asarray(scenario.observation_noise)
        noise = np.stack([(g.noise.standard_normal((scenario.n_steps + 1, 4)) * std).astype(np.float32) for g in gens])
    return EpisodeDraws(
        x0=scenario.initial_state.sample_many([g.initial_state for g in gens]),
        reference_theta=scenario.reference.sample_many([g.reference for g in gens]),
        disturbance_theta=scenario.disturbance.sample_many([g.disturbance for g in gens]),
        params=params,
        drawn_params=drawn,
        noise=noise,
        drawn_effects=tuple(scenario.effect_randomization.sample(g.effects) for g in gens),
    )


def draw_episode(scenario: Scenario, gens: Generators) -> EpisodeDraw:
    """Draw an episode's initial state, reference, disturbance, plant and noise."""
    batch = draw_episodes(scenario, [gens])
    return EpisodeDraw(
        x0=batch.x0[0],
        reference_theta=batch.reference_theta[0],
        disturbance_theta=batch.disturbance_theta[0],
        params=batch.params[0],
        drawn_params=batch.drawn_params[0],
        noise=None if batch.noise is None else batch.noise[0],
        drawn_effects=batch.drawn_effects[0],
    )


class Effects(NamedTuple):
    """The non-idealities of one episode that :class:`~flexjoint_gym.scenarios.EffectRandomization`
    may draw: the scenario's values, with the drawn ones in their place."""

    link_coulomb_friction: float  # [N·m]
    motor_coulomb_friction: float  # [N·m]
    input_delay: int  # [control periods]
    torque_lag: float  # [s]
    encoder_counts: int  # [counts/rev], 0: exact angles


def episode_effects(scenario: Scenario, drawn: dict[str, float | int]) -> Effects:
    """The effects of an episode of ``scenario`` whose randomized effects were drawn as ``drawn``."""
    return Effects(*(drawn.get(name, getattr(scenario, name)) for name in Effects._fields))


def half_stage_step(dt: float, substeps: int) -> float:
    """The time grid's spacing h/2 = dt / (2 · substeps): the integrator's stages fall on it.

    Step k starts at ``(2 · substeps · k) · h/2``; both environments compute every time
    this way, so they evaluate references and disturbances at bit-identical times.
    """
    return dt / (2 * substeps)


def within_limits(x1, x2, x3, x4, angle_limit: float, velocity_limit: float):
    """True where the state is finite and inside the runaway bounds (floats or arrays)."""
    return (
        (abs(x1) <= angle_limit) & (abs(x3) <= angle_limit) & (abs(x2) <= velocity_limit) & (abs(x4) <= velocity_limit)
    )


def check_within_limits(owner: str, name: str, x0: np.ndarray, scenario: Scenario) -> None:
    """ValueError naming ``owner.name`` unless every state of ``x0`` (``(4,)`` or ``(N, 4)``) is within the limits."""
    a, v = scenario.angle_limit, scenario.velocity_limit
    limits = np.array([a, v, a, v])
    if np.any(np.abs(x0) > limits):
        raise ValueError(
            f"{owner}.{name} must lie within the runaway limits (|x1|, |x3| <= {a:g} rad, |x2|, |x4| <= {v:g} rad/s), "
            f"got {np.asarray(x0).tolist()}"
        )


def termination_reason(state: np.ndarray) -> TerminationReason:
    """Why a state outside :func:`within_limits` ended the episode."""
    return TerminationReason.RUNAWAY if np.all(np.isfinite(state)) else TerminationReason.NON_FINITE


def observation_space(scenario: Scenario) -> spaces.Box:
    """The flat float32 observation Box (layout in :mod:`flexjoint_gym.observation`).

    The state bounds are the runaway limits (plus five noise standard deviations); the
    reference bounds are the reference's own bounds on each derivative.
    """
    noise = 5.0 * np.asarray(scenario.observation_noise)
    a, v = scenario.angle_limit, scenario.velocity_limit
    state_high = np.array([a, v, a, v]) + noise
    if scenario.has_sensors:
        state_high = np.minimum(state_high + sensor_margin(scenario), MAX_BOUND)
    ref_high = np.asarray(scenario.reference.bounds(), dtype=float)
    if ref_high.shape != (5,) or not np.all(np.isfinite(ref_high)):
        raise ValueError(f"Scenario.reference.bounds() must be 5 finite numbers (one per derivative), got {ref_high!r}")
    high = np.concatenate([state_high, ref_high * (1.0 + 1e-6) + 1e-6]).astype(np.float32)
    assert high.shape == (observation.SIZE,)
    return spaces.Box(-high, high, dtype=np.float32)


def sensor_margin(scenario: Scenario) -> np.ndarray:
    """How far the sensors may read beyond the state's bounds, ``(4,)``: an encoder count on the angles;
    a count and the angles' noise (10 std) per period on a velocity estimate."""
    counts = min((c for c in scenario.encoder_choices if c), default=0)  # the coarsest encoder
    q = 2.0 * np.pi / counts if counts else 0.0
    margin = np.array([q, 0.0, q, 0.0])
    if scenario.velocity_measurement is VelocityMeasurement.BACKWARD_DIFFERENCE:
        sigma = np.asarray(scenario.observation_noise)
        margin[1] = (q + 10.0 * sigma[0]) / scenario.dt
        margin[3] = (q + 10.0 * sigma[2]) / scenario.dt
    return margin


def clip_observation(obs: np.ndarray, space: spaces.Box) -> np.ndarray:
    """Replace non-finite entries and clip to the space (for terminal observations)."""
    return np.clip(np.nan_to_num(obs, nan=0.0), space.low, space.high)
