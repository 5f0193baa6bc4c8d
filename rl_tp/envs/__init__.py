"""Environments shipped with rl_tp; ``register_envs()`` makes them available to gymnasium."""

import gymnasium as gym

POMMERMAN_ENV_ID = "rl_tp/MiniPommerman-v0"


def register_envs() -> None:
    """Register ``rl_tp/MiniPommerman-v0`` and ``rl_tp/PaperAtari-v0`` with gymnasium (idempotent)."""
    from rl_tp.envs.atari import register_atari_envs

    if POMMERMAN_ENV_ID not in gym.registry:
        gym.register(id=POMMERMAN_ENV_ID, entry_point="rl_tp.envs.pommerman.env:MiniPommermanEnv")
    register_atari_envs()
