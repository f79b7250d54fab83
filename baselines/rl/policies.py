"""Policies of this package for stable-baselines3 (needs torch and stable-baselines3, the ``rl`` extra).

In a hyperparameter file: ``policy: baselines.rl.policies.OddMlpPolicy`` (rl-zoo3 imports a
dotted policy name, and so does ``flexjoint train``).
"""

from __future__ import annotations

try:
    from stable_baselines3.common.policies import ActorCriticPolicy
    from torch import nn
except ImportError as err:  # pragma: no cover
    raise ImportError(f"baselines.rl.policies needs the 'rl' extra: pip install 'flexjoint-gym[rl]' ({err})") from err

__all__ = ["ODD_ACTIVATIONS", "OddMlpPolicy"]

#: activations f with f(−x) = −f(x), under which an MLP without biases is odd
ODD_ACTIVATIONS = ("Tanh", "Softsign", "Hardtanh", "Identity")


class OddMlpPolicy(ActorCriticPolicy):
    """PPO's ``MlpPolicy`` whose actor is an odd function of the features: μ(−f) = −μ(f).

    The plant and the task are symmetric under the mirror x → −x about the hanging
    position: gravity's sin x1 is odd, the distributions of references, disturbances and
    initial states are symmetric, and every feature is odd. The best policy is then odd too.
    An MLP's biases break the symmetry, and what they learn is a constant torque that the
    feedback must balance with a constant error: with a linear actor, an offset of 0.3–1 mrad,
    the larger part of its steady error. This actor's biases are fixed at zero and its
    activation must be odd (``tanh``, PPO's default); the critic is PPO's own.
    """

    def _build(self, lr_schedule) -> None:
        if self.activation_fn.__name__ not in ODD_ACTIVATIONS:
            raise ValueError(
                f"OddMlpPolicy needs an odd activation_fn (one of {ODD_ACTIVATIONS}), got {self.activation_fn.__name__}"
            )
        super()._build(lr_schedule)
        for module in [*self.mlp_extractor.policy_net.modules(), self.action_net]:
            if isinstance(module, nn.Linear) and module.bias is not None:
                nn.init.zeros_(module.bias)
                module.bias.requires_grad_(False)  # no gradient: the optimizer leaves it at 0
