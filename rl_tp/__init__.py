"""rl_tp."""
