"""Policies of this package for stable-baselines3 (needs torch and stable-baselines3, the ``rl`` extra).

In a hyperparameter file: ``policy: baselines.rl.policies.OddMlpPolicy`` (rl-zoo3 imports a
dotted policy name, and so does ``flexjoint train``).

==========================  =========  ========================================================
policy                      algorithm  what it changes in SB3's ``MlpPolicy``
==========================  =========  ========================================================
:class:`OddMlpPolicy`       PPO        the actor is odd: no biases, an odd activation
:class:`ZeroActorPolicy`    PPO        the actor's last layer starts at zero: μ(f) = 0
:class:`OddZeroActorPolicy` PPO        both: an odd actor whose last layer starts at zero
:class:`ZeroActorSACPolicy` SAC        the actor's mean layer starts at zero: tanh(μ) = 0
:class:`ZeroActorTD3Policy` TD3        the actor's last layer starts at zero (actor and target)
==========================  =========  ========================================================

An actor that starts at zero starts as the design's zero action: under ``smc-residual``
(:mod:`baselines.rl.actions`) training begins as exactly the tuned SMC, and under
``feedforward`` as the flatness feedforward alone. Only the last linear layer (weights and
bias) is zeroed: its gradient is not zero (its inputs are the features or the hidden layer's
output), so the actor moves away from zero at the first update, and the hidden layers follow.
The critics, the exploration noise (PPO's ``log_std``, SAC's entropy) and the hidden layers
keep SB3's initialization.
"""

from __future__ import annotations

try:
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy
    from torch import nn
except ImportError as err:  # pragma: no cover
    raise ImportError(f"baselines.rl.policies needs the 'rl' extra: pip install 'flexjoint-gym[rl]' ({err})") from err

__all__ = [
    "ODD_ACTIVATIONS",
    "OddMlpPolicy",
    "OddZeroActorPolicy",
    "ZeroActorPolicy",
    "ZeroActorSACPolicy",
    "ZeroActorTD3Policy",
    "zero_last_linear",
]

#: activations f with f(−x) = −f(x), under which an MLP without biases is odd
ODD_ACTIVATIONS = ("Tanh", "Softsign", "Hardtanh", "Identity")


def zero_last_linear(module: nn.Module) -> nn.Linear:
    """Set the weights and bias of the last ``nn.Linear`` inside ``module`` to zero; returns it."""
    linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
    if not linears:
        raise ValueError(f"no linear layer to zero in {module!r}")
    last = linears[-1]
    with torch.no_grad():
        last.weight.zero_()
        if last.bias is not None:
            last.bias.zero_()
    return last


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


class ZeroActorPolicy(ActorCriticPolicy):
    """PPO's ``MlpPolicy`` whose action mean starts at zero: ``action_net`` (weights and bias) is
    zeroed after SB3's initialization (which, with ``ortho_init``, would give it gain 0.01)."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        zero_last_linear(self.action_net)


class OddZeroActorPolicy(OddMlpPolicy):
    """:class:`OddMlpPolicy` whose ``action_net`` weights also start at zero: an odd actor (no
    biases, so no constant torque) that starts as the design's zero action."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        zero_last_linear(self.action_net)


class ZeroActorSACPolicy(SACPolicy):
    """SAC's ``MlpPolicy`` whose actor's mean layer ``mu`` starts at zero, so that its
    deterministic action tanh(μ) is 0."""

    def make_actor(self, features_extractor=None):
        actor = super().make_actor(features_extractor)
        zero_last_linear(actor.mu)
        return actor


class ZeroActorTD3Policy(TD3Policy):
    """TD3's ``MlpPolicy`` whose actor's last linear layer starts at zero, so that its action
    tanh(·) is 0; the target actor is a copy of it, as SB3 makes it."""

    def make_actor(self, features_extractor=None):
        actor = super().make_actor(features_extractor)
        zero_last_linear(actor.mu)
        return actor
