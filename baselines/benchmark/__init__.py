"""The benchmark: episode metrics, the one evaluation of a policy, and ``flexjoint compare``."""
