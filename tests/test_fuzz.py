"""Hypothesis fuzz: every keyword of gym.make and of FlexibleJointParams, and actions in both envs.

Whatever the input, the outcome is one of two: a working env (finite observations inside the
space, rewards within their bounds), or a ValueError/TypeError whose message names the owner
and the parameter. Nothing fails deep inside numpy.
"""

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flexjoint_gym  # noqa: F401
from flexjoint_gym.env import FlexibleJointEnv
from flexjoint_gym.params import FlexibleJointParams
from flexjoint_gym.vector_env import FlexibleJointVectorEnv

FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: The message of a refused input starts with its owner (and the parameter).
NAMED = re.compile(
    r"^(unknown scenario|Scenario\.|FlexibleJointEnv\.|FlexibleJointParams\.|RewardWeights\.|ParamRandomization\."
    r"|EffectRandomization\.|InitialState\.|FlexibleJointVectorEnv\.|FlexibleJoint-v0 keywords? \w+=)"
)

MAKE_KEYWORDS = (
    "scenario",
    "params",
    "reference",
    "disturbance",
    "dt",
    "substeps",
    "max_torque",
    "episode_seconds",
    "initial_state",
    "param_randomization",
    "observation_noise",
    "reward_weights",
    "link_coulomb_friction",
    "motor_coulomb_friction",
    "friction_velocity_scale",
    "input_delay",
    "torque_lag",
    "torque_slew_rate",
    "encoder_counts",
    "velocity_measurement",
    "effect_randomization",
    "render_mode",
)
PARAM_FIELDS = ("m", "k", "l", "g", "I", "J", "link_damping", "motor_damping")

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-4, max_value=1e3),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.integers(min_value=-3, max_value=2000),
)
anything = st.one_of(
    st.none(),
    st.booleans(),
    numbers,
    st.complex_numbers(),
    st.text(max_size=4),
    st.sampled_from(["0.1", "tracking", "paper-regulation", "hardware-like", "rgb_array", "human", "ascii", ""]),
    st.sampled_from(["exact", "backward-difference", math.inf, 0.05, 0.5, 4096, 1, 2]),
    st.lists(numbers, max_size=6),
    st.lists(st.floats(min_value=-0.5, max_value=0.5), min_size=4, max_size=4),
    st.dictionaries(st.sampled_from(["k", "J", "m", "error", "effort", "x"]), numbers, max_size=2),
)


def _exercise(env, steps: int, rng: np.random.Generator) -> None:
    """Reset and step: every observation finite and inside the space, every reward within its bounds."""
    obs, _ = env.reset(seed=int(rng.integers(1000)))
    low = env.unwrapped.scenario.reward_weights.lower_bound
    assert env.observation_space.contains(obs) and np.all(np.isfinite(obs))
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        assert env.observation_space.contains(obs) and np.all(np.isfinite(obs))
        assert np.all((low <= np.asarray(r)) & (np.asarray(r) <= 0.0))
        if np.all(term) or np.all(trunc):
            obs, _ = env.reset()


def _make_or_refuse(make, steps: int = 3) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # gym.make warns about unknown render modes before refusing
            env = make()
    except (ValueError, TypeError) as err:
        assert NAMED.match(str(err)), f"unnamed refusal: {type(err).__name__}: {err}"
        return
    _exercise(env, steps, np.random.default_rng(0))
    env.close()


def _fuzz_make(kwargs) -> None:
    if kwargs.get("render_mode") == "human":
        kwargs["render_mode"] = None  # no window in the fuzz
    _make_or_refuse(lambda: gym.make("FlexibleJoint-v0", **kwargs))


def _fuzz_params(fields) -> None:
    try:
        params = FlexibleJointParams(**fields)
    except ValueError as err:
        assert NAMED.match(str(err)), str(err)
        return
    for name in PARAM_FIELDS:  # stored normalized
        value = getattr(params, name)
        assert isinstance(value, float) or (isinstance(value, np.ndarray) and value.dtype == np.float64)
    if params.batch_size is None:
        _make_or_refuse(lambda: gym.make("FlexibleJoint-v0", params=params))


make_kwargs = st.dictionaries(st.sampled_from(MAKE_KEYWORDS), anything, max_size=3)
#: The non-idealities with values near their valid ranges, so that many are accepted and stepped.
_plausible = st.one_of(st.floats(min_value=0.0, max_value=5.0), st.just(0.0), st.just(math.inf))
nonideality_kwargs = st.fixed_dictionaries(
    {},
    optional={
        "scenario": st.sampled_from(["tracking", "paper-regulation", "hardware-like"]),
        "link_coulomb_friction": st.one_of(_plausible, numbers),
        "motor_coulomb_friction": st.one_of(_plausible, numbers),
        "friction_velocity_scale": st.one_of(st.floats(min_value=1e-3, max_value=10.0), numbers),
        "input_delay": st.one_of(st.integers(min_value=-1, max_value=12), anything),
        "torque_lag": st.one_of(st.floats(min_value=0.0, max_value=0.1), numbers),
        "torque_slew_rate": st.one_of(st.floats(min_value=-1.0, max_value=1e5), _plausible, numbers),
        "encoder_counts": st.one_of(st.integers(min_value=-1, max_value=2**33), anything),
        "velocity_measurement": st.one_of(st.sampled_from(["exact", "backward-difference", "central"]), anything),
        "observation_noise": st.sampled_from([0.0, 0.01, 1.0]),
        "episode_seconds": st.just(0.1),
    },
)
#: Ranges of the drawn effects near the valid ones (pairs, choices), and anything, under a few substeps.
_EFFECTS = ("link_coulomb_friction", "motor_coulomb_friction", "input_delay", "torque_lag", "encoder_counts")
_effect_value = st.one_of(
    st.tuples(st.floats(min_value=0.0, max_value=5.0), st.floats(min_value=0.0, max_value=5.0)),
    st.tuples(st.integers(min_value=-1, max_value=4), st.integers(min_value=-1, max_value=4)),
    st.tuples(st.floats(min_value=0.0, max_value=0.05), st.floats(min_value=0.0, max_value=0.05)),
    st.lists(st.integers(min_value=-1, max_value=2**33), max_size=4),
    st.lists(st.sampled_from([0, 64, 1024, 4096]), min_size=1, max_size=3),
    anything,
)
effect_kwargs = st.fixed_dictionaries(
    {
        "effect_randomization": st.one_of(
            st.dictionaries(st.sampled_from([*_EFFECTS, "x"]), _effect_value, max_size=5), anything
        )
    },
    optional={
        "scenario": st.sampled_from(["tracking", "hardware-like"]),
        "substeps": st.sampled_from([2, 4, 7, 12]),
        "velocity_measurement": st.sampled_from(["exact", "backward-difference"]),
        "observation_noise": st.sampled_from([0.0, 0.01]),
        "episode_seconds": st.just(0.1),
    },
)
param_fields = st.dictionaries(
    st.sampled_from(PARAM_FIELDS), st.one_of(anything, st.floats(min_value=0.5, max_value=2.0)), max_size=3
)
actions = st.one_of(
    anything,
    st.lists(st.one_of(numbers, st.complex_numbers(), st.booleans(), st.text(max_size=2)), min_size=1, max_size=2),
    st.floats(allow_nan=True, allow_infinity=True, width=32).map(lambda v: np.array([v], np.float32)),
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(lambda v: np.array([v])),
    st.complex_numbers().map(lambda v: np.array([v])),
)


@FAST
@given(make_kwargs)
def test_every_make_keyword_is_accepted_or_refused_by_name(kwargs):
    _fuzz_make(kwargs)


@FAST
@given(nonideality_kwargs)
def test_every_nonideality_is_accepted_or_refused_by_name_and_never_nan(kwargs):
    _make_or_refuse(lambda: gym.make("FlexibleJoint-v0", **kwargs), steps=12)
    _make_or_refuse(lambda: FlexibleJointVectorEnv(2, **kwargs), steps=12)


@FAST
@given(effect_kwargs)
def test_every_effect_randomization_is_accepted_or_refused_by_name_and_never_nan(kwargs):
    _make_or_refuse(lambda: gym.make("FlexibleJoint-v0", **kwargs), steps=12)
    _make_or_refuse(lambda: FlexibleJointVectorEnv(2, **kwargs), steps=12)


@FAST
@given(param_fields)
def test_every_params_field_is_accepted_or_refused_by_name(fields):
    _fuzz_params(fields)


def _fuzz_single_action(env, action) -> None:
    try:
        obs, r, *_ = env.step(action)
    except ValueError as err:
        assert str(err).startswith("FlexibleJointEnv.step: action must"), str(err)
        return
    a = np.asarray(action, dtype=float).reshape(-1)
    assert a.shape == (1,) and math.isfinite(a[0])
    assert env.observation_space.contains(obs) and math.isfinite(r)


def _fuzz_vector_action(vec, action) -> None:
    batch = np.array([action, action], dtype=object) if not isinstance(action, np.ndarray) else None
    for candidate in (action, batch, np.broadcast_to(np.asarray(action), (2,) + np.shape(action))):
        if candidate is None:
            continue
        try:
            obs, r, *_ = vec.step(np.asarray(candidate))
        except ValueError as err:
            assert str(err).startswith("FlexibleJointVectorEnv.step: actions must"), str(err)
            continue
        assert vec.observation_space.contains(obs) and np.all(np.isfinite(r))


@FAST
@given(actions)
def test_every_action_is_applied_or_refused_by_name_in_both_envs(action):
    env = FlexibleJointEnv(episode_seconds=0.05)
    env.reset(seed=0)
    _fuzz_single_action(env, action)
    vec = FlexibleJointVectorEnv(2, episode_seconds=0.05)
    vec.reset(seed=0)
    _fuzz_vector_action(vec, action)


@pytest.mark.slow
@SLOW
@given(make_kwargs)
def test_every_make_keyword_many_examples(kwargs):
    _fuzz_make(kwargs)


@pytest.mark.slow
@SLOW
@given(nonideality_kwargs)
def test_every_nonideality_many_examples(kwargs):
    test_every_nonideality_is_accepted_or_refused_by_name_and_never_nan.hypothesis.inner_test(kwargs)


@pytest.mark.slow
@SLOW
@given(effect_kwargs)
def test_every_effect_randomization_many_examples(kwargs):
    test_every_effect_randomization_is_accepted_or_refused_by_name_and_never_nan.hypothesis.inner_test(kwargs)


@pytest.mark.slow
@SLOW
@given(param_fields)
def test_every_params_field_many_examples(fields):
    _fuzz_params(fields)


@pytest.mark.slow
@SLOW
@given(actions)
def test_every_action_many_examples(action):
    test_every_action_is_applied_or_refused_by_name_in_both_envs.hypothesis.inner_test(action)
