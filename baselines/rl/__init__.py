"""The RL wing: features and action designs (numpy), their wrappers, and training with stable-baselines3."""
