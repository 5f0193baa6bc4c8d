"""What the predictability probe (`probe`) records of a checkpoint's episodes, and the N its run had.

Each step keeps what the TP head had to go on: the observation as the
module saw it (float32, after `rollout`'s batching), the recurrent state fed
into the step where the module has one, the trunk's features (the shared
encoder's output, `Columns.EMBEDDINGS`, which the TP head reads), and the
head's own prediction. Everything comes from the module's own forward
passes, so any network the module builds (MLP, CNN, LSTM, a preset's) is
recorded alike.

N is the tracker's value when the checkpoint was written: the tracker's window
is part of the learner's checkpoint state (`rl_tp.tp.learner`), so the targets
i/N are the ones the head was being trained towards at that point, not a
length measured afterwards on the probe's own episodes.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import tree
from ray.rllib.core.columns import Columns

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.progress_bar import ProgressBar
from rl_tp.analysis.rollout import MODULES_DIR, Agent, EpisodeRollout, make_env, one_torch_thread, play_episode
from rl_tp.tp.estimators import make_estimator
from rl_tp.tp.learner import TRACKER_STATE_KEY

LEARNER_STATE = MODULES_DIR.parent / "state.pkl"


@dataclass(frozen=True)
class ProbeEpisode:
    """One played episode, step by step: `observations` [T, *obs], `features` [T, F], `states` [T, S] (None
    for a module without one) and the roll-out (its length and the online head's predictions)."""

    observations: np.ndarray
    features: np.ndarray
    states: np.ndarray | None
    rollout: EpisodeRollout

    @property
    def length(self) -> int:
        return self.rollout.length

    @property
    def predictions(self) -> np.ndarray:
        return self.rollout.tp_predictions


@dataclass(frozen=True)
class TrackerLength:
    """N as the run's tracker had it: its value, its estimator ("mean" or "ema") and the episodes behind it
    (those in the mean's window; every one reported, for the EMA)."""

    value: float
    estimator: str
    episodes: int


class _StepRecorder:
    """`rollout.play_episode`'s step hook: keeps each step's observation, recurrent state and features."""

    def __init__(self) -> None:
        self.observations: list[np.ndarray] = []
        self.features: list[np.ndarray] = []
        self.states: list[np.ndarray] = []

    def __call__(self, batch: dict[str, Any], trained: dict[str, Any]) -> None:
        stateful = Columns.STATE_IN in batch
        observation = batch[Columns.OBS][0, 0] if stateful else batch[Columns.OBS][0]
        self.observations.append(observation.numpy().copy())
        self.features.append(trained[Columns.EMBEDDINGS].reshape(-1).numpy().copy())
        if stateful:
            leaves = [torch.as_tensor(leaf).reshape(-1) for leaf in tree.flatten(batch[Columns.STATE_IN])]
            self.states.append(torch.cat(leaves).numpy().copy())

    def episode(self, rollout: EpisodeRollout) -> ProbeEpisode:
        return ProbeEpisode(
            np.stack(self.observations),
            np.stack(self.features),
            np.stack(self.states) if self.states else None,
            rollout,
        )


def record_episodes(
    agent: Agent, episodes: int, explore: bool, seed: int, max_env_steps: int | None = None
) -> list[ProbeEpisode]:
    """Play up to `episodes` episodes (seeded `seed`, `seed+1`, ...), starting none once `max_env_steps` steps
    are recorded; the episode that crosses the bound is played to its end, since a cut episode has no length.

    A progress bar on stderr counts the episodes.
    """
    if not agent.has_tp_head:
        raise AnalysisError(agent.algorithm, "the checkpoint's module has no TP head; the probe reads its TP output")
    env = make_env(agent, render=False)
    recorded: list[ProbeEpisode] = []
    steps = 0
    try:
        with one_torch_thread(), ProgressBar("playing", episodes) as bar:
            torch.manual_seed(seed)
            for index in range(episodes):
                if max_env_steps is not None and steps >= max_env_steps:
                    bar.note = f"{steps} steps, stopped at --max-env-steps {max_env_steps}"
                    break
                recorder = _StepRecorder()
                rollout = play_episode(agent, env, explore, seed + index, record=False, on_step=recorder)
                recorded.append(recorder.episode(rollout))
                steps += rollout.length
                bar.update(len(recorded), f"{steps} steps")
    finally:
        env.close()
    return recorded


def tracker_length(checkpoint: Path) -> TrackerLength:
    """N from the tracker state in the checkpoint's learner state (`learner_group/learner/state.pkl`)."""
    path = checkpoint / LEARNER_STATE
    try:
        with path.open("rb") as handle:
            state = pickle.load(handle)
    except FileNotFoundError:
        raise AnalysisError(checkpoint, f"holds no learner state ({LEARNER_STATE})") from None
    except Exception as error:  # Any unpickling failure means the same to the user.
        raise AnalysisError(path, f"cannot be read ({type(error).__name__}: {error})") from None
    tracker = state.get(TRACKER_STATE_KEY) if isinstance(state, dict) else None
    if not isinstance(tracker, dict):
        raise AnalysisError(
            checkpoint, "its learner state holds no TP tracker, so N (the run's mean length) is unknown"
        )
    estimator = make_estimator(tracker.get("kind", "mean"), tracker.get("window", 100), tracker.get("decay", 0.99))
    estimator.set_state(tracker)
    value = estimator.value()
    if value is None or not value > 0:
        raise AnalysisError(checkpoint, "its TP tracker had no finished episode yet, so N is unknown")
    kind = tracker.get("kind", "mean")
    episodes = len(tracker.get("lengths", ())) if kind == "mean" else estimator.total_reported
    return TrackerLength(float(value), kind, episodes)
