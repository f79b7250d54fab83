"""Tests of flexjoint_gym.core: seeding, episode draws, the time grid, limits and the observation space."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexjoint_gym import core, observation
from flexjoint_gym.references import Constant, Reference
from flexjoint_gym.scenarios import get_scenario


def _gens(seed: int) -> core.Generators:
    return core.spawn_generators(np.random.default_rng(seed))


def test_spawned_generators_are_deterministic_and_independent():
    a, b = _gens(0), _gens(0)
    assert a._fields == ("initial_state", "reference", "disturbance", "params", "noise", "effects")
    for g, h in zip(a, b, strict=True):
        assert g.random() == h.random()  # same seed, same streams
    draws = [g.random(4) for g in _gens(1)]
    for i in range(len(draws)):
        for j in range(i):
            assert not np.array_equal(draws[i], draws[j])  # each component has its own stream
    assert not np.array_equal(_gens(2).initial_state.random(4), _gens(3).initial_state.random(4))


def test_the_effects_stream_leaves_the_five_older_streams_as_they_were():
    """The streams are the SeedSequence's children in order: a sixth child changes none of the first five."""
    for seed in (0, 7, 123):
        rng = np.random.default_rng(seed)
        root = np.random.SeedSequence(int(rng.integers(0, 2**63 - 1)))
        five = [np.random.default_rng(child) for child in root.spawn(5)]
        six = _gens(seed)
        for old, new in zip(five, six[:5], strict=True):
            assert old.random(8).tobytes() == new.random(8).tobytes()


def test_draw_episode_draws_the_effects_from_their_own_stream():
    ranges = {"motor_coulomb_friction": (1.0, 2.0), "input_delay": (0, 3), "encoder_counts": (0, 1024, 4096)}
    sc = get_scenario("hardware-like").with_overrides(effect_randomization=ranges, substeps=6)
    plain = get_scenario("hardware-like").with_overrides(substeps=6)
    ep, ep0 = core.draw_episode(sc, _gens(5)), core.draw_episode(plain, _gens(5))
    assert ep.drawn_effects == sc.effect_randomization.sample(_gens(5).effects)
    assert ep0.drawn_effects == {}
    for a, b in zip(ep[:4], ep0[:4], strict=True):  # the other draws are those without the randomization
        assert a == b if isinstance(a, dict) else np.array_equal(a, b)
    fx = core.episode_effects(sc, ep.drawn_effects)
    assert fx.torque_lag == sc.torque_lag and fx.motor_coulomb_friction == ep.drawn_effects["motor_coulomb_friction"]


def test_draw_episode_uses_each_components_own_stream():
    sc = get_scenario("tracking").with_overrides(param_randomization={"k": 0.2}, observation_noise=0.01)
    ep = core.draw_episode(sc, _gens(5))
    g = _gens(5)
    np.testing.assert_array_equal(ep.x0, sc.initial_state.sample(g.initial_state))
    np.testing.assert_array_equal(ep.reference_theta, sc.reference.sample(g.reference))
    np.testing.assert_array_equal(ep.disturbance_theta, sc.disturbance.sample(g.disturbance))
    drawn = sc.param_randomization.sample(sc.params, g.params)
    assert ep.drawn_params == drawn and ep.params == sc.params.replace(**drawn)
    noise = (g.noise.standard_normal((sc.n_steps + 1, 4)) * 0.01).astype(np.float32)
    np.testing.assert_array_equal(ep.noise, noise)


def test_draw_episode_without_randomization_or_noise():
    sc = get_scenario("paper-regulation")
    ep = core.draw_episode(sc, _gens(0))
    assert ep.params is sc.params and ep.drawn_params == {} and ep.noise is None
    np.testing.assert_array_equal(ep.x0, [0.3, 0.5, 0.3, 0.5])


def test_time_grid_and_limits():
    assert core.half_stage_step(0.01, 2) == 0.0025
    assert core.half_stage_step(0.001, 1) == 0.0005
    lim, vlim = 1.0, 10.0
    assert core.within_limits(1.0, -10.0, -1.0, 10.0, lim, vlim)  # the bounds themselves are inside
    for outside in ((1.01, 0, 0, 0), (0, 10.5, 0, 0), (0, 0, -1.5, 0), (0, 0, 0, -11.0), (math.nan, 0, 0, 0)):
        assert not core.within_limits(*outside, lim, vlim)
    batch = core.within_limits(np.array([0.0, 2.0]), np.zeros(2), np.zeros(2), np.array([0.0, math.inf]), lim, vlim)
    np.testing.assert_array_equal(batch, [True, False])
    assert core.termination_reason(np.array([1e6, 0, 0, 0])) is core.TerminationReason.RUNAWAY
    assert core.termination_reason(np.array([math.nan, 0, 0, 0])) is core.TerminationReason.NON_FINITE
    assert core.TerminationReason.RUNAWAY == "runaway state"


def test_observation_space_bounds_are_the_limits_and_the_reference_bounds():
    sc = get_scenario("paper-tracking-1hz").with_overrides(observation_noise=(0.1, 0.0, 0.2, 0.0))
    space = core.observation_space(sc)
    assert space.shape == (observation.SIZE,) and space.dtype == np.float32
    a, v = sc.angle_limit, sc.velocity_limit
    w = 2 * math.pi
    expected = [a + 0.5, v, a + 1.0, v] + [(w**k) * (1 + 1e-6) + 1e-6 for k in range(5)]
    np.testing.assert_allclose(space.high, np.float32(expected), rtol=1e-7)
    np.testing.assert_array_equal(space.low, -space.high)


@dataclasses.dataclass(frozen=True)
class _Unbounded(Constant):
    def bounds(self) -> np.ndarray:
        return np.array([1.0, math.inf, 0.0, 0.0, 0.0])


def test_observation_space_rejects_a_reference_with_infinite_bounds():
    assert issubclass(_Unbounded, Reference)
    sc = dataclasses.replace(get_scenario("paper-regulation"), reference=_Unbounded())
    with pytest.raises(ValueError, match=r"^Scenario.reference.bounds\(\) must be 5 finite numbers"):
        core.observation_space(sc)


def test_clip_observation_makes_a_terminal_observation_finite_and_inside():
    space = core.observation_space(get_scenario("paper-regulation"))
    obs = np.array([math.nan, 1e9, -1e9, 0.5, 0, 0, 0, 0, 0], np.float32)
    clipped = core.clip_observation(obs, space)
    assert space.contains(clipped)
    np.testing.assert_array_equal(clipped[:4], [0.0, space.high[1], space.low[2], 0.5])
