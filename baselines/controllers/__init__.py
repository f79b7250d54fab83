"""Model-based controllers behind SB3's ``predict``: the paper's SMC, LQR and feedback linearization."""
