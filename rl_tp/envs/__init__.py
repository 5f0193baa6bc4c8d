"""Environments shipped with rl_tp; ``register_envs()`` makes them available to gymnasium.

`atari` is the paper's Atari setting (`rl_tp/PaperAtari-v0`), `bipedal` the
authors' BipedalWalker setting (`rl_tp/PaperBipedalWalker-v0`), `pommerman` the
Mini Pommerman simulator and its RLlib env (`rl_tp/MiniPommerman-v0`), `minatar`
MinAtar's five small Atari-like games (`rl_tp/MinAtar-v0`), `clock` a diagnostic env whose
observation carries the TP target (`rl_tp/Clock-v0`). All are registered
by entry point, so their extras load only when an env is made.

May import: the foundation modules only (an environment knows nothing of TP,
studies or RLlib algorithms).
"""

import gymnasium as gym

POMMERMAN_ENV_ID = "rl_tp/MiniPommerman-v0"


PAPER_ATARI_ENV_ID = "rl_tp/PaperAtari-v0"

MINATAR_ENV_ID = "rl_tp/MinAtar-v0"

PAPER_BIPEDAL_ENV_ID = "rl_tp/PaperBipedalWalker-v0"

CLOCK_ENV_ID = "rl_tp/Clock-v0"


def register_envs() -> None:
    """Register ``rl_tp/MiniPommerman-v0``, ``rl_tp/PaperAtari-v0``, ``rl_tp/MinAtar-v0`` and
    ``rl_tp/PaperBipedalWalker-v0``, and the diagnostic ``rl_tp/Clock-v0`` (idempotent).

    All are registered by entry point, so no extra (`pommerman`, `atari`,
    `minatar`, `box2d`) is imported here; making an env whose extra is missing raises
    one line naming it. ALE's own ids are registered when `ale_py` is installed.
    """
    from rl_tp._extras import missing

    if POMMERMAN_ENV_ID not in gym.registry:
        gym.register(id=POMMERMAN_ENV_ID, entry_point="rl_tp.envs.pommerman.env:MiniPommermanEnv")
    if MINATAR_ENV_ID not in gym.registry:
        gym.register(id=MINATAR_ENV_ID, entry_point="rl_tp.envs.minatar:MinAtarEnv")
    if PAPER_BIPEDAL_ENV_ID not in gym.registry:
        gym.register(id=PAPER_BIPEDAL_ENV_ID, entry_point="rl_tp.envs.bipedal:PaperBipedalWalkerEnv")
    if CLOCK_ENV_ID not in gym.registry:
        gym.register(id=CLOCK_ENV_ID, entry_point="rl_tp.envs.clock:ClockEnv")
    if missing("atari"):
        if PAPER_ATARI_ENV_ID not in gym.registry:
            gym.register(id=PAPER_ATARI_ENV_ID, entry_point="rl_tp.envs.atari:PaperAtariEnv")
        return
    from rl_tp.envs.atari import register_atari_envs

    register_atari_envs()
