"""Episode records: every completed training episode of every trial, in `episodes.csv`.

The paper's figures are built from individual episodes, not from the
iteration means Tune logs. `EpisodeRecorder` (an RLlib callback) buffers each
completed episode's return, length and outcome (who won, from the final
step's info: `rl_tp.recording.outcomes`) on its EnvRunner. The return is the
env's own where the env reports it in the final info under `env_episode_return`
(an env that trains on clipped rewards, `rl_tp/PaperBipedalWalker-v0`), else
the sum of the rewards RLlib saw and, once per training
iteration on the algorithm's side, drains every EnvRunner into the result
under `EPISODES_KEY`. `EpisodesCsvCallback` (a Tune callback, on the driver)
removes that key from the result before Tune's loggers see it and appends the
rows to `<trial dir>/episodes.csv`, which Tune syncs to the storage path with
the trial's other files (and which a resumed trial fetches back first).

No episode is written twice: rows carry the training iteration they arrived
in, and when a restored trial reports an iteration again (it resumed from an
earlier checkpoint) the rows of the replayed iterations are dropped first
(`rl_tp.recording.tables`, the same filter and atomic rewrite as `progress.csv`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, NamedTuple

import pyarrow.fs
import ray
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.tune import Callback

from rl_tp.recording.outcomes import episode_outcome
from rl_tp.recording.tables import (
    EPISODE_COLUMNS,
    EPISODES_FILE,
    append_rows,
    conform_columns,
    drop_replayed,
    last_iteration,
)
from rl_tp.tp.callbacks import episode_length

EPISODES_KEY = "rl_tp_episodes"
THROUGHPUT_KEY = "env_steps_per_s"
NODE_KEY = "ray_node_id"
BUFFER_ATTR = "_rl_tp_episode_buffer"
PENDING_ATTR = "_rl_tp_pending_episodes"
ENV_RETURN_INFO_KEY = "env_episode_return"
"""Final-info key of an episode's unclipped return (written by `rl_tp.envs.bipedal`, read here by name)."""
MAX_BUFFERED = 100_000
DRAIN_TIMEOUT_S = 60.0


def reported_return(final_info: dict[str, Any], summed_return: float) -> float:
    """An episode's return as rl-tp reports it: the env's own where its final info gives one
    (`ENV_RETURN_INFO_KEY`: PaperBipedalWalker's unclipped return), else the sum of the rewards it trained on."""
    env_return = final_info.get(ENV_RETURN_INFO_KEY)
    return float(summed_return if env_return is None else env_return)


class EpisodeRecord(NamedTuple):
    """What `episodes.csv` keeps of one completed episode besides its trial, iteration, steps and time."""

    episode_return: float
    length: int
    outcome: str  # `rl_tp.recording.outcomes.OUTCOMES`, or "" where the env reports none


def _drain(env_runner) -> list[EpisodeRecord]:
    episodes = getattr(env_runner, BUFFER_ATTR, [])
    setattr(env_runner, BUFFER_ATTR, [])
    return episodes


class EpisodeRecorder(RLlibCallback):
    """Collects an `EpisodeRecord` of every completed training episode and reports them per iteration.

    Each result also gets the iteration's env steps/s (`THROUGHPUT_KEY`, for the
    progress table) and the Ray node that ran the trial (`NODE_KEY`).
    """

    def on_episode_end(self, *, episode, prev_episode_chunks=None, env_runner=None, **kwargs) -> None:
        if env_runner is None or env_runner.config.in_evaluation:
            return
        chunks = list(prev_episode_chunks or []) + [episode]
        # Only the last step's info is read: it is the one that says who won, and the env's own return.
        final_info = episode.get_infos(-1) or {}
        episode_return = reported_return(final_info, sum(chunk.get_return() for chunk in chunks))
        length = episode_length(episode)
        outcome = episode_outcome(final_info)
        buffer = getattr(env_runner, BUFFER_ATTR, None)
        if buffer is None:
            buffer = []
            setattr(env_runner, BUFFER_ATTR, buffer)
        buffer.append(EpisodeRecord(episode_return, length, outcome))
        if len(buffer) > MAX_BUFFERED:  # Bounded if the driver stops draining (e.g. it is gone).
            del buffer[:-MAX_BUFFERED]

    def on_train_result(self, *, algorithm, result: dict, **kwargs) -> None:
        group = algorithm.env_runner_group
        drained = group.foreach_env_runner(_drain, local_env_runner=True, timeout_seconds=DRAIN_TIMEOUT_S)
        episodes = getattr(algorithm, PENDING_ATTR, []) + [episode for batch in drained for episode in batch]
        steps = result.get("env_runners", {}).get("num_env_steps_sampled_lifetime")
        # An iteration can end before any EnvRunner's metrics reach the result (A3C's workers report
        # with their gradients; actors still starting on a busy machine). Its episodes wait for the
        # first result that says how many env steps were sampled, so every row has its step count.
        setattr(algorithm, PENDING_ATTR, episodes if steps is None else [])
        result[EPISODES_KEY] = [] if steps is None else episodes
        result[NODE_KEY] = ray.get_runtime_context().get_node_id()  # Which cluster node ran the trial.
        result[THROUGHPUT_KEY] = self._throughput(algorithm, result, steps)

    @staticmethod
    def _throughput(algorithm, result: dict, steps) -> float:
        """Env steps per second of wall time since the previous result with a step count.

        The first result after a (re)start has no previous one: it reports its own iteration's
        steps over the iteration's time. NaN where neither is known.
        """
        now = time.time()
        previous = getattr(algorithm, "_rl_tp_throughput_mark", None)
        if steps is None:
            return float("nan")
        algorithm._rl_tp_throughput_mark = (now, steps)
        if previous is not None and now > previous[0]:
            return (steps - previous[1]) / (now - previous[0])
        sampled = result.get("env_runners", {}).get("num_env_steps_sampled")
        seconds = result.get("time_this_iter_s")
        return sampled / seconds if sampled and seconds else float("nan")


class EpisodesCsvCallback(Callback):
    """Writes the episodes each result carries to the trial's `episodes.csv`."""

    def __init__(self) -> None:
        super().__init__()
        self._last_iteration: dict[str, int] = {}

    def on_trial_result(self, iteration: int, trials: list, trial, result: dict[str, Any], **info) -> None:
        episodes = result.pop(EPISODES_KEY, None)
        if episodes is None:
            return
        path = Path(trial.local_path) / EPISODES_FILE
        current = int(result.get("training_iteration", 0))
        last = self._last_iteration.get(trial.trial_id)
        if last is None:  # First result of this trial in this driver session.
            self._restore_from_storage(trial, path)
            conform_columns(path, EPISODE_COLUMNS)  # A file written before the `outcome` column.
            last = last_iteration(path) or 0
        if current <= last:
            drop_replayed(path, current)
        self._last_iteration[trial.trial_id] = current
        self._append(path, trial, current, result, episodes)

    @staticmethod
    def _restore_from_storage(trial, path: Path) -> None:
        """A resumed trial writes into a fresh driver staging folder: fetch its earlier rows first.

        Tune's own loggers do the same for `progress.csv` (`Logger._restore_from_remote`).
        """
        if not trial.checkpoint or path.exists():
            return
        remote = Path(trial.storage.trial_fs_path, EPISODES_FILE).as_posix()
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            pyarrow.fs.copy_files(remote, path.as_posix(), source_filesystem=trial.storage.storage_filesystem)
        except FileNotFoundError:
            pass  # The trial reported no episode before its checkpoint.

    @staticmethod
    def _append(path: Path, trial, iteration: int, result: dict[str, Any], episodes: list[EpisodeRecord]) -> None:
        steps: float | None = result.get("env_runners", {}).get("num_env_steps_sampled_lifetime")
        wall = result.get("time_total_s")
        append_rows(path, EPISODE_COLUMNS, [[str(trial), iteration, steps, wall, *episode] for episode in episodes])
