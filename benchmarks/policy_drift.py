"""A study checkpoint's A3C policy held frozen, then trained on: how far one checkpoint stands from the training curve.

A study's curves are its training episodes, each played while the weights change with
every update (on BipedalWalker about a hundred updates fall within one episode). A
checkpoint played with its weights held fixed (`rl-tp evaluate`) is one moment of that
moving policy. Found on BipedalWalker (docs/results.md): the two can differ by hundreds
of return. This script measures, on one A3C checkpoint of a study, in this process, with
A3C's own worker code (`A3CEnvRunner`, K envs each):

1. `frozen`: the checkpoint's weights on W workers' samplers, `--env-steps` env steps
   in all; the workers compute their gradients as in training, and none is applied.
2. `training`: from the same weights, the central learner (restored with its optimizer
   state) applies each worker's gradients in turn and sends that worker the new
   weights, as the A3C driver does with one request in flight per worker.
3. `frozen_after`: the weights `training` reached, held fixed, as in 1.

In every phase an observer (one more worker, K envs) plays one rollout per round of W
updates on the latest weights, and its gradients are never applied (`<phase>_observer`):
in `training` it sees the same moving weights as the workers, but no update was fitted to
its own episodes; in the frozen phases it is a second sample of the same frozen policy.
Beside them, `recorded`: the trial's last `--training-episodes` training episodes up to
the checkpoint's iteration (`episodes.csv`). Each phase starts its episodes afresh and
takes every episode started before its cut (`--env-steps` worker env steps), each played
to its end (for at most `--env-steps` more; `episodes_cut` counts any still under way),
with the return rl-tp reports (the env's own where it gives one: PaperBipedalWalker's
unclipped return). With TP on, N is
fixed at the mean length of the `recorded` episodes, the tracker's figure at that time.

    python benchmarks/policy_drift.py CHECKPOINT [--env-steps 40000] [--above 250]
    python benchmarks/policy_drift.py --quick CHECKPOINT   # 600 env steps per phase (CI: a CartPole checkpoint)
"""

from __future__ import annotations

import json
import pickle
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from benchlib import benchmark_parser, emit, parse_and_begin, versions
from ray.rllib.utils.numpy import convert_to_numpy

from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.recording.episodes import reported_return
from rl_tp.recording.tables import EPISODES_FILE
from rl_tp.study.build import build_algorithm_config
from rl_tp.tp.callbacks import episode_length

PHASES = ("frozen", "training", "frozen_after")


class DriftError(Exception):
    """A checkpoint this script cannot measure; the message names the file and what is wrong."""


def trial_settings(checkpoint: Path) -> tuple[dict[str, Any], int]:
    """The study runner's `params.json` of the checkpoint's trial and the checkpoint's training iteration."""
    if not checkpoint.is_dir():
        raise DriftError(f"{checkpoint}: no such folder; pass a study trial's checkpoint_NNNNNN")
    params_file = checkpoint.parent / "params.json"
    try:
        params = json.loads(params_file.read_text())
    except (OSError, ValueError) as error:
        raise DriftError(f"{params_file}: cannot be read ({error}); pass a study trial's checkpoint_NNNNNN") from None
    if params.get("algorithm") != "A3C":
        raise DriftError(f"{params_file}: key algorithm is {params.get('algorithm')!r}; allowed: 'A3C'")
    state_file = checkpoint / "algorithm_state.pkl"
    try:
        with state_file.open("rb") as handle:
            iteration = int(pickle.load(handle)["training_iteration"])
    except (OSError, KeyError, pickle.UnpicklingError) as error:
        raise DriftError(f"{state_file}: no training_iteration ({error})") from None
    return params, iteration


def recorded_episodes(checkpoint: Path, iteration: int, count: int) -> pd.DataFrame:
    """The trial's last `count` training episodes up to the checkpoint's iteration."""
    episodes = pd.read_csv(checkpoint.parent / EPISODES_FILE)
    return episodes[episodes.training_iteration <= iteration].tail(count)


def return_figures(returns: list[float], lengths: list[int], above: float | None) -> dict[str, float | None]:
    """Count, mean, median and 10/90% quantiles of the returns, mean length, and the share above `above`."""
    values = np.asarray(returns, dtype=float)
    if not len(values):
        return {"episodes": 0}
    figures = {
        "episodes": len(values),
        "return_mean": float(values.mean()),
        "return_median": float(np.median(values)),
        "return_q10": float(np.quantile(values, 0.1)),
        "return_q90": float(np.quantile(values, 0.9)),
        "length_mean": float(np.mean(lengths)),
    }
    if above is not None:
        figures["share_above"] = float(np.mean(values > above))
    return figures


class EpisodeSink:
    """The episodes one sampler ends within a phase, taken without the bias of a cut-off.

    Stopping at a fixed env step would drop each env's episode under way, and the longer an
    episode, the likelier it is to be under way: on BipedalWalker, where a walk lasts two to
    three times as long as a fall and each env ends only one to three episodes in a phase, the
    share of walks would come out too low. So after the cut (`close`), each env's episode under
    way is still taken when it ends, and none started after the cut is.
    """

    def __init__(self) -> None:
        self.episodes: list[tuple[int, float]] = []
        self._waiting: set[int] | None = None

    def open(self) -> None:
        self.episodes.clear()
        self._waiting = None

    def close(self, num_envs: int) -> None:
        self._waiting = set(range(num_envs))

    @property
    def waiting(self) -> int:
        """Envs whose episode under way at the cut has not ended yet."""
        return len(self._waiting or ())

    def callback(self):
        """The `on_episode_end` callback that feeds this sink.

        A plain function: RLlib deep-copies its config, which would copy a callable object (and
        a bound method's object) and leave this one empty.
        """

        def record(*, episode, prev_episode_chunks=None, env_index: int = 0, **_: Any) -> None:
            if self._waiting is not None:
                if env_index not in self._waiting:
                    return
                self._waiting.discard(env_index)
            summed = sum(chunk.get_return() for chunk in [*(prev_episode_chunks or []), episode])
            self.episodes.append((episode_length(episode), reported_return(episode.get_infos(-1) or {}, summed)))

        return record


class Drift:
    """W in-process A3C workers, one observer and a central learner, all starting from one checkpoint.

    The observer gets the same stream of weights as the workers, one rollout per round of W
    updates (the lag a worker has between two of its own rollouts), but its gradients are never
    applied: its episodes are played by moving weights that were not fitted to them.
    """

    def __init__(self, checkpoint: Path, params: dict[str, Any], mean_length: float) -> None:
        workers = max(1, int(params["resources"]["env_runners"]))

        def worker(index: int, sink: EpisodeSink) -> A3CEnvRunner:
            config = build_algorithm_config(params).callbacks(on_episode_end=sink.callback())
            return A3CEnvRunner(config=config, worker_index=index, num_workers=workers + 1)

        self.worker_sinks = [EpisodeSink() for _ in range(workers)]
        self.observer_sink = EpisodeSink()
        self.workers = [worker(i + 1, sink) for i, sink in enumerate(self.worker_sinks)]
        self.observer = worker(workers + 1, self.observer_sink)
        config = self.workers[0].config
        spec = config.get_multi_rl_module_spec(spaces=self.workers[0].get_spaces(), inference_only=False)
        self.central = config.learner_class(config=config, module_spec=spec)
        self.central.build()
        self.central.restore_from_path(checkpoint / "learner_group" / "learner")
        for each in self.workers:
            if hasattr(each.gradient_learner, "fix_mean_episode_length"):
                each.gradient_learner.fix_mean_episode_length(mean_length)
        self.start = self._weights()

    def _weights(self) -> dict[str, torch.Tensor]:
        return {name: param.detach().clone() for name, param in self.central.named_parameters()}

    def _send_weights(self, receivers: list[A3CEnvRunner]) -> None:
        weights = convert_to_numpy(self.central.module.get_state())
        for receiver in receivers:
            receiver.set_module_weights(weights, self.central.weights_version)

    def play(self, env_steps: int, train: bool) -> dict[str, Any]:
        """Everyone on the current weights and fresh episodes, then worker rollouts round-robin.

        After `env_steps` worker env steps the phase goes on (training too, if it trains) until
        every env's episode under way has ended (`EpisodeSink`), for at most `env_steps` more.
        Returns (length, return) of the workers' and of the observer's episodes, the updates
        applied, the worker env steps played and the episodes still under way at the end.
        """
        sinks = [*self.worker_sinks, self.observer_sink]
        samplers = [*self.workers, self.observer]
        for sink in sinks:
            sink.open()
        self._send_weights(samplers)
        for sampler in samplers:
            sampler.restart_episodes()
        done, turn, updates, cut = 0, 0, 0, False
        while done < 2 * env_steps:
            if done >= env_steps and not cut:
                for sink, sampler in zip(sinks, samplers, strict=True):
                    sink.close(sampler.num_envs)
                cut = True
            if cut and not any(sink.waiting for sink in sinks):
                break
            index = turn % len(self.workers)
            turn += 1
            result = self.workers[index].sample_and_compute_gradients()
            done += result["env_steps"]
            if train:
                self.central.apply_named_gradients(result["gradients"], env_steps_sampled_lifetime=done)
                self._send_weights([self.workers[index]])
                updates += 1
            if turn % len(self.workers) == 0:
                if train:
                    self._send_weights([self.observer])
                self.observer.sample_rollout()
        return {
            "episodes": [e for sink in self.worker_sinks for e in sink.episodes],
            "observed": list(self.observer_sink.episodes),
            "updates": updates,
            "env_steps": done,
            "cut": sum(sink.waiting for sink in sinks),
        }

    def max_weight_change(self) -> float:
        now = self._weights()
        return max(float((now[name] - before).abs().max()) for name, before in self.start.items())


def main() -> None:
    parser = benchmark_parser(__doc__, "600 env steps per phase")
    parser.add_argument("checkpoint", type=Path, help="a study trial's checkpoint_NNNNNN folder (an A3C trial)")
    parser.add_argument("--env-steps", type=int, default=40_000, help="env steps per phase, all workers together")
    parser.add_argument("--training-episodes", type=int, default=100, help="recorded training episodes to compare")
    parser.add_argument("--above", type=float, default=None, help="also report the share of returns above this")
    args = parse_and_begin(parser)
    env_steps = 600 if args.quick else args.env_steps
    checkpoint = args.checkpoint.resolve()
    try:
        params, iteration = trial_settings(checkpoint)
        recorded = recorded_episodes(checkpoint, iteration, args.training_episodes)
    except (DriftError, OSError) as error:
        sys.exit(f"policy_drift.py: {error}")
    if recorded.empty:
        sys.exit(
            f"policy_drift.py: {checkpoint.parent / EPISODES_FILE}: no training episode up to iteration {iteration}"
        )
    torch.set_num_threads(1)  # One worker per core, as in the study.
    mean_length = float(recorded.episode_length.mean())
    drift = Drift(checkpoint, params, mean_length)
    figures = {"recorded": return_figures(list(recorded.episode_return), list(recorded.episode_length), args.above)}
    for phase in PHASES:
        played = drift.play(env_steps, train=phase == "training")
        episodes, observed = played["episodes"], played["observed"]
        figures[phase] = return_figures([r for _, r in episodes], [n for n, _ in episodes], args.above)
        figures[phase].update(env_steps=played["env_steps"], episodes_cut=played["cut"])
        figures[f"{phase}_observer"] = return_figures([r for _, r in observed], [n for n, _ in observed], args.above)
        if phase == "training":
            figures[phase].update(updates=played["updates"], max_weight_change=drift.max_weight_change())
    config = {
        "checkpoint": str(checkpoint),
        "trial": checkpoint.parent.name,
        "iteration": iteration,
        "tp_coeff": params["tp"]["coeff"],
        "workers": len(drift.workers),
        "envs_per_worker": int(params["resources"]["envs_per_env_runner"]),
        "env_steps_per_phase": env_steps,
        "training_episodes": len(recorded),
        "mean_length_n": mean_length,
        "above": args.above,
    }
    emit("policy_drift", config, figures, versions(["ray", "torch", "gymnasium"]))
    print()
    print(
        f"{'episodes of':<22} {'count':>8} {'median':>8} {'mean':>8} {'q10':>8} {'q90':>8}"
        + ("  above" if args.above is not None else "")
    )
    for row in figures:
        f = figures[row]
        if not f["episodes"]:
            print(f"{row:<22} {0:>8}")
            continue
        share = f"  {f['share_above']:.2f}" if args.above is not None else ""
        print(
            f"{row:<22} {f['episodes']:>8} {f['return_median']:>8.1f} {f['return_mean']:>8.1f} "
            f"{f['return_q10']:>8.1f} {f['return_q90']:>8.1f}{share}"
        )


if __name__ == "__main__":
    main()
