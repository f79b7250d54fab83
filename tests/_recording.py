"""A VecEnv wrapper that records what passes through it, for the bit-for-bit action tests."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper


class RecordVecEnv(VecEnvWrapper):
    """Keeps the last observations (``obs``), the actions sent to the env (``sent``) and the dones."""

    def reset(self):
        self.obs = self.venv.reset()
        return self.obs

    def step_async(self, actions):
        self.sent = np.array(actions, copy=True)
        self.venv.step_async(actions)

    def step_wait(self):
        self.obs, rewards, self.dones, infos = self.venv.step_wait()
        return self.obs, rewards, self.dones, infos
