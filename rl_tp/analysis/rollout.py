"""Play a checkpoint's policy on its environment, recording the TP head's prediction at every step.

The checkpoint's *learner* module is restored (`learner_group/learner/rl_module/
<module>`), not the EnvRunner's: EnvRunners hold inference-only copies, which
RLlib builds without the TP head (`get_non_inference_attributes`). Restoring
the module alone needs no Ray cluster. The environment and its config come
from the study runner's `params.json` of the checkpoint's trial (plain JSON,
readable whatever version of the code wrote it), else from the algorithm
config pickled in the checkpoint. Actions come from
`forward_inference` (greedy: the action distribution made deterministic) or
`forward_exploration` (sampled); the TP prediction from `forward_train` on the
same observation and recurrent state. Stateful (LSTM) modules carry
`Columns.STATE_IN` from step to step.

Loading a checkpoint unpickles it: a checkpoint from an untrusted source can
execute arbitrary code.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModule

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.study import CHECKPOINT_MARKER, PARAMS_FILE
from rl_tp.recording.episodes import reported_return
from rl_tp.tp.columns import TP_PREDICTIONS

MODULES_DIR = Path("learner_group", "learner", "rl_module")
DEFAULT_MODULE = "default_policy"


@dataclass
class Agent:
    """A restored policy and the environment it was trained on."""

    module: RLModule
    env_id: Any
    env_config: dict[str, Any]
    algorithm: str
    has_tp_head: bool
    tp_clip: bool = True
    """Whether the run clipped its TP targets at 1 (`with_terminal_prediction`'s `clip`; True unless it says not)."""


@dataclass
class EpisodeRollout:
    """One played episode: return, length, the TP prediction at each step, the last info, frames if recorded.

    `frames`, when recorded, holds `length + 1` images: the one each step acts
    on and the final one (the game's end: who was blown up, where the pole fell).
    `episode_return` is the env's own where its final info reports one (`env_episode_return`:
    PaperBipedalWalker's unclipped return, not the clipped rewards it trains on), as in `episodes.csv`.
    """

    episode_return: float
    length: int
    tp_predictions: np.ndarray
    final_info: dict[str, Any]
    frames: list[np.ndarray] = field(default_factory=list)


def _algorithm_config(checkpoint: Path) -> dict[str, Any]:
    try:
        with (checkpoint / "class_and_ctor_args.pkl").open("rb") as handle:
            stored = pickle.load(handle)
        algo_class = stored["class"]
        config = stored["ctor_args_and_kwargs"][0][0]
    except Exception as error:  # Any unpickling failure means the same to the user.
        raise AnalysisError(
            checkpoint, f"its algorithm config cannot be read ({type(error).__name__}: {error})"
        ) from None
    config = config if isinstance(config, dict) else config.to_dict()
    return {**config, "algorithm_name": getattr(algo_class, "__name__", "?")}


def _trial_settings(checkpoint: Path) -> dict[str, Any] | None:
    """Algorithm, env id and env config from the runner's `params.json` beside the checkpoint, if it is one
    of a study's.

    Preferred to `class_and_ctor_args.pkl`: Ray pickles the trial's algorithm
    class by value, with the project's methods referred to by name, so a
    checkpoint written before a method was renamed no longer unpickles; the
    study's own record of the trial still reads.
    """
    try:
        params = json.loads((checkpoint.parent / PARAMS_FILE).read_text())
    except (OSError, ValueError):
        return None
    env = params.get("env") if isinstance(params, dict) else None
    if not (isinstance(env, dict) and isinstance(env.get("id"), str) and isinstance(params.get("algorithm"), str)):
        return None  # Not the runner's layout (e.g. a plain `tune.Tuner` run's params.json).
    settings = {"algorithm_name": params["algorithm"], "env": env["id"], "env_config": env.get("config") or {}}
    tp = params.get("tp")
    if isinstance(tp, dict) and isinstance(tp.get("clip"), bool):
        settings["learner_config_dict"] = {"tp_clip": tp["clip"]}
    return settings


def restore(checkpoint: str | Path, module_id: str = DEFAULT_MODULE) -> Agent:
    """Restore the learner module and environment of an RLlib (new API stack) algorithm checkpoint."""
    # Absolute: RLlib passes the path to pyarrow, which refuses relative ones ("URI has empty scheme").
    path = Path(os.path.abspath(os.path.expanduser(str(checkpoint))))
    if not path.is_dir():
        raise AnalysisError(
            path, "does not exist" if not path.exists() else "is not a folder (expected an RLlib checkpoint folder)"
        )
    if not (path / CHECKPOINT_MARKER).exists():
        raise AnalysisError(
            path,
            f"is not an RLlib algorithm checkpoint (no {CHECKPOINT_MARKER}); pass a trial's checkpoint_NNNNNN folder",
        )
    module_dir = path / MODULES_DIR / module_id
    if not module_dir.is_dir():
        raise AnalysisError(path, f"holds no learner module '{module_id}' under {MODULES_DIR}")
    config = _trial_settings(path) or _algorithm_config(path)
    import rl_tp  # noqa: F401  (registers the project's environments)

    rllib_logger = logging.getLogger("ray.rllib")
    level = rllib_logger.level
    rllib_logger.setLevel(logging.ERROR)  # RLlib's own deprecation notice about its module constructor.
    try:
        module = RLModule.from_checkpoint(module_dir)
    finally:
        rllib_logger.setLevel(level)
    module.eval()
    return Agent(
        module,
        config.get("env"),
        dict(config.get("env_config") or {}),
        config["algorithm_name"],
        hasattr(module, "tp_head"),
        bool((config.get("learner_config_dict") or {}).get("tp_clip", True)),
    )


def make_env(agent: Agent, render: bool) -> gym.Env:
    """The agent's environment; with `render`, in `rgb_array` mode where the env offers it."""
    if not isinstance(agent.env_id, str):
        raise AnalysisError(str(agent.env_id), "only environments registered with gymnasium by id can be rolled out")
    env = gym.make(agent.env_id, **agent.env_config)
    if render and "rgb_array" in env.unwrapped.metadata.get("render_modes", []):
        env.close()
        env = gym.make(agent.env_id, render_mode="rgb_array", **agent.env_config)
    return env


def _frame(env: gym.Env, observation: np.ndarray) -> np.ndarray | None:
    """An RGB frame: the env's rendering, else an image-shaped observation (Atari's 1x80x80 frame)."""
    if env.render_mode == "rgb_array":
        return np.asarray(env.render())
    obs = np.asarray(observation, dtype=float)
    if obs.ndim == 3 and obs.shape[0] in (1, 3):
        obs = np.moveaxis(obs, 0, -1)
    if obs.ndim == 3 and obs.shape[-1] == 1:
        obs = obs[..., 0]
    if obs.ndim not in (2, 3):
        return None
    scaled = (obs - obs.min()) / (obs.max() - obs.min() or 1.0)
    gray = (scaled * 255).astype(np.uint8)
    return np.stack([gray] * 3, axis=-1) if gray.ndim == 2 else gray


def _batch(observation: np.ndarray, state: Any) -> dict[str, Any]:
    obs = torch.as_tensor(np.asarray(observation, dtype=np.float32)).unsqueeze(0)
    if state is None:
        return {Columns.OBS: obs}
    return {Columns.OBS: obs.unsqueeze(1), Columns.STATE_IN: state}


def _initial_state(module: RLModule) -> Any:
    if not module.is_stateful():
        return None
    return {k: torch.as_tensor(v).unsqueeze(0) for k, v in module.get_initial_state().items()}


def _action(agent: Agent, output: dict[str, Any], explore: bool, space: gym.Space) -> Any:
    module = agent.module
    dist_class = module.get_exploration_action_dist_cls() if explore else module.get_inference_action_dist_cls()
    dist = dist_class.from_logits(output[Columns.ACTION_DIST_INPUTS])
    if not explore:
        dist = dist.to_deterministic()
    action = dist.sample().reshape(-1, *space.shape)[0].numpy()
    if isinstance(space, gym.spaces.Box):
        return np.clip(action, space.low, space.high).astype(space.dtype)
    return action.item() if action.ndim == 0 else action


StepHook = Callable[[dict[str, Any], dict[str, Any]], None]
"""Called at every step of an episode with a TP head: the module's input batch and its `forward_train` output."""


def play_episode(
    agent: Agent, env: gym.Env, explore: bool, seed: int | None, record: bool, on_step: StepHook | None = None
) -> EpisodeRollout:
    """Play one episode to its end (termination or truncation).

    `on_step` sees what the TP head saw at each step (the observation, the
    recurrent state, the trunk's features), for the probe (`probe.record`)
    that records more of a step than the prediction.
    """
    observation, info = env.reset(seed=seed)
    state = _initial_state(agent.module)
    predictions, frames, total, steps, done = [], [], 0.0, 0, False
    while not done:
        if record and (frame := _frame(env, observation)) is not None:
            frames.append(frame)
        batch = _batch(observation, state)
        with torch.no_grad():
            output = agent.module.forward_exploration(batch) if explore else agent.module.forward_inference(batch)
            if agent.has_tp_head:
                trained = agent.module.forward_train(batch)
                predictions.append(float(trained[TP_PREDICTIONS].reshape(-1)[0]))
                if on_step is not None:
                    on_step(batch, trained)
        state = output.get(Columns.STATE_OUT) if state is not None else None
        observation, reward, terminated, truncated, info = env.step(_action(agent, output, explore, env.action_space))
        total += float(reward)
        steps += 1
        done = terminated or truncated
    if record and (frame := _frame(env, observation)) is not None:
        frames.append(frame)
    return EpisodeRollout(reported_return(info, total), steps, np.asarray(predictions), dict(info), frames)


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Torch on one thread while episodes are played, then as before.

    A batch of one observation gains nothing from more threads, and on a busy
    machine torch's thread pool's spinning made a step 20 to 300 times slower
    (1.3 ms vs 350 ms on two shared cores).
    """
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def play(
    agent: Agent, episodes: int, explore: bool = False, seed: int = 0, record_first: bool = False
) -> list[EpisodeRollout]:
    """Play `episodes` episodes (seeded `seed`, `seed+1`, ...) on one torch thread; record frames of the first
    if asked."""
    env = make_env(agent, render=record_first)
    try:
        with one_torch_thread():
            torch.manual_seed(seed)
            return [play_episode(agent, env, explore, seed + i, record_first and i == 0) for i in range(episodes)]
    finally:
        env.close()
