"""Tests of baselines.benchmark.batch: N episodes side by side equal N single-env episodes.

The oracle is :func:`baselines.benchmark.metrics.rollout` of the same policy in a single env
reset with each seed. Without the random multi-sine disturbance every episode is bit-identical,
for the controllers and for an agent with memory. With it, the vector env sums the disturbance's
sines with a matrix product (BLAS) and the single env with einsum, which differ in the last bits;
the episodes then agree to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint_gym  # noqa: F401 - registers FlexibleJoint-v0
from baselines.benchmark.batch import rollout_batch
from baselines.benchmark.conditions import get_condition
from baselines.benchmark.metrics import rollout
from baselines.controllers.feedback_linearization import FeedbackLinearizationController
from baselines.controllers.lqr import LQRController
from baselines.controllers.smc import TUNED_10MS_GAINS, SlidingModeController
from baselines.rl.agents import load_shipped
from flexjoint_gym.disturbances import ZeroDisturbance

BUILDERS = {
    "smc": lambda env: SlidingModeController.for_env(env, **TUNED_10MS_GAINS),
    "lqr": LQRController.for_env,
    "fl": FeedbackLinearizationController.for_env,
    "ppo": lambda env: load_shipped("ppo").for_env(env),  # memory: ∫e1 dt and the previous action
}
SEEDS = [5, 0, 17, 3]


def both(name: str, condition):
    cond = get_condition(condition)
    policy = BUILDERS[name](cond.make_env(nominal=True))
    batch = rollout_batch(policy, cond, SEEDS)
    env = cond.make_env()
    single = [rollout(env, BUILDERS[name](cond.make_env(nominal=True)), s) for s in SEEDS]
    return batch, single


FIELDS = ("t", "state", "reference", "torque", "reward")


@pytest.mark.parametrize("name", list(BUILDERS))
@pytest.mark.parametrize(
    "condition",
    [
        get_condition("tracking").with_env(
            "tracking, no disturbance", disturbance=ZeroDisturbance(), episode_seconds=3.0
        ),
        get_condition("mismatch-40%").with_env(
            "mismatch, no disturbance", disturbance=ZeroDisturbance(), episode_seconds=3.0
        ),
        "paper-tracking-1hz",
    ],
    ids=["tracking-no-disturbance", "mismatch-no-disturbance", "paper-tracking-1hz"],
)
def test_batched_episodes_are_bit_identical_to_single_env_episodes(name, condition):
    batch, single = both(name, condition)
    for b, s in zip(batch, single, strict=True):
        for field in FIELDS:
            assert np.array_equal(getattr(b, field), getattr(s, field)), field
        assert (b.terminated, b.termination) == (s.terminated, s.termination)


@pytest.mark.parametrize("name", ["smc", "ppo"])
def test_under_the_random_disturbance_they_agree_to_1e_12(name):
    batch, single = both(name, get_condition("tracking").with_env(episode_seconds=3.0))
    for b, s in zip(batch, single, strict=True):
        np.testing.assert_allclose(b.state, s.state, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b.torque, s.torque, rtol=1e-10, atol=1e-10)


def test_an_episode_that_terminates_early_ends_its_trajectory_there():
    class Runaway:  # full torque on copy 1 (seed 0) only: its state runs away and terminates
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            a = np.zeros((len(obs), 1), np.float32)
            a[1] = 1.0
            return a, None

    cond = get_condition("paper-regulation").with_env(episode_seconds=20.0, max_torque=500.0)
    trajs = rollout_batch(Runaway(), cond, [7, 0, 9])
    assert [t.terminated for t in trajs] == [False, True, False]
    assert trajs[1].n_steps < trajs[0].n_steps == trajs[2].n_steps == 2000
    assert trajs[1].termination == "runaway state" and trajs[1].t[-1] == pytest.approx(trajs[1].n_steps * 0.01)


def test_no_seeds_no_trajectories():
    assert rollout_batch(BUILDERS["lqr"], get_condition("tracking"), []) == []
