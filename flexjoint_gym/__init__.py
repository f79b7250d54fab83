"""flexjoint-gym: the single-link flexible-joint arm as a Gymnasium environment."""

from flexjoint_gym.params import FlexibleJointParams

__all__ = ["FlexibleJointParams"]
__version__ = "0.1.0"
