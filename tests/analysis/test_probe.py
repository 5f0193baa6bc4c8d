"""`rl-tp probe`: the predictability probe, on environments where the TP target is readable and where it is not,
and end to end on a real PPO + TP checkpoint.

The synthetic environments fix the answer: one shows a step counter in its
observation and always lasts `COUNTER_LENGTH` steps (i/N is a function of the
observation), the other shows a constant and lasts a random number of steps
(no function of the observation can know i, but a recurrent network can count).
"""

import io
import json
import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from rl_tp.analysis import AnalysisError
from rl_tp.analysis.probe import (
    CLIPPED,
    CLOCK,
    CONSTANT,
    FEATURES,
    FRESH,
    ONLINE,
    STATE,
    UNCLIPPED,
    probe,
    split_episodes,
)
from rl_tp.analysis.probe.fit import ModuleTPOutput, fit_ridge, fresh_copy, predict_network
from rl_tp.analysis.probe.record import LEARNER_STATE, ProbeEpisode, record_episodes, tracker_length
from rl_tp.analysis.probe.score import bootstrap_counts, episode_sums, score
from rl_tp.analysis.progress_bar import ProgressBar
from rl_tp.analysis.rollout import Agent, EpisodeRollout
from rl_tp.cli import probe as probe_cli

COUNTER_LENGTH = 20


class CounterEnv(gym.Env):
    """Observation: the step index / 10 and a noise feature; every episode lasts `COUNTER_LENGTH` steps."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        return np.array([self.t / 10, self.np_random.normal()], dtype=np.float32)

    def step(self, action):
        self.t += 1
        return self._obs(), 1.0, self.t >= COUNTER_LENGTH, False, {}


class ConstantEnv(gym.Env):
    """Observation: always the same; an episode lasts 5 to 40 steps, drawn at reset."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.length = 0, int(self.np_random.integers(5, 41))
        return np.ones(2, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.ones(2, dtype=np.float32), 1.0, self.t >= self.length, False, {}


def recorded(env: gym.Env, episodes: int, online: float = 0.5) -> list[ProbeEpisode]:
    """Episodes played with random actions, recorded as the probe records them: the observation doubles as the
    trunk's features, and the "online head" predicts `online` throughout (a collapsed head)."""
    result = []
    for seed in range(episodes):
        observations, (obs, _), done = [], env.reset(seed=seed), False
        while not done:
            observations.append(obs)
            obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
            done = terminated or truncated
        steps = np.stack(observations)
        rollout = EpisodeRollout(float(len(steps)), len(steps), np.full(len(steps), online), {})
        result.append(ProbeEpisode(steps, steps.copy(), None, rollout))
    return result


class MLP(torch.nn.Module):
    """A small feed-forward network with a sigmoid output, as a TP head: `[B, T, 2]` -> `[B, T]`."""

    def __init__(self):
        super().__init__()
        self.net = torch.nn.Sequential(torch.nn.Linear(2, 32), torch.nn.Tanh(), torch.nn.Linear(32, 1))

    def forward(self, obs):
        return torch.sigmoid(self.net(obs)).squeeze(-1)


class GRU(torch.nn.Module):
    """A small recurrent network with a sigmoid output, started from a zero state for every sequence."""

    def __init__(self):
        super().__init__()
        self.rnn = torch.nn.GRU(2, 16, batch_first=True)
        self.out = torch.nn.Linear(16, 1)

    def forward(self, obs):
        return torch.sigmoid(self.out(self.rnn(obs)[0])).squeeze(-1)


def seeded(network_class):
    def make():
        torch.manual_seed(0)
        return network_class()

    return make


def r2(result, name):
    return result.scores[name][CLIPPED]["r2"].value


def test_a_fresh_network_reads_the_step_counter_and_the_clock_is_exact():
    episodes = recorded(CounterEnv(), 16)
    result = probe(episodes, COUNTER_LENGTH, seeded(MLP), sequential=False, fit_steps=600, resamples=500)
    assert r2(result, FRESH) > 0.95
    assert r2(result, FEATURES) > 0.99  # the counter is linear in the "features"
    assert r2(result, CLOCK) == pytest.approx(1.0)  # N is the fixed length: the clock is the target
    assert result.fixed_length == COUNTER_LENGTH
    assert r2(result, CONSTANT) == 0.0
    assert result.scores[CONSTANT][CLIPPED]["pearson"].value != result.scores[CONSTANT][CLIPPED]["pearson"].value
    assert result.scores[ONLINE][CLIPPED]["r2"].value < 0  # the collapsed head at 0.5 is worse than the mean
    low, high = result.scores[FRESH][CLIPPED]["r2"].low, result.scores[FRESH][CLIPPED]["r2"].high
    assert low <= r2(result, FRESH) <= high


def test_a_run_without_clipping_is_fitted_on_the_unclipped_target():
    episodes = recorded(CounterEnv(), 8)
    result = probe(episodes, COUNTER_LENGTH / 2, seeded(MLP), sequential=False, clip=False, fit_steps=10)
    assert result.fit_target == UNCLIPPED
    assert result.scores[FEATURES][UNCLIPPED]["r2"].value > 0.99  # i/N up to 1.9: linear in the counter
    assert result.scores[FEATURES][CLIPPED]["r2"].value < 0.9  # ... and not min(1, i/N)


def test_nothing_reads_a_constant_observation_but_a_recurrent_network_counts():
    episodes = recorded(ConstantEnv(), 24)
    lengths = {e.length for e in episodes}
    assert len(lengths) > 5
    mean_length = float(np.mean([e.length for e in episodes]))
    feed_forward = probe(episodes, mean_length, seeded(MLP), sequential=False, fit_steps=600, resamples=500)
    assert abs(r2(feed_forward, FRESH)) < 0.1
    assert r2(feed_forward, FEATURES) == pytest.approx(0.0, abs=1e-6)  # constant features: the fit mean
    assert CLOCK not in feed_forward.scores and feed_forward.fixed_length is None
    recurrent = probe(episodes, mean_length, seeded(GRU), sequential=True, fit_steps=300, resamples=500)
    assert r2(recurrent, FRESH) > 0.8  # trained on whole episodes, its state counts the steps


def test_ridge_recovers_a_linear_target_and_ignores_noise():
    rng = np.random.default_rng(0)
    inputs = [rng.normal(size=(30, 3)) for _ in range(6)]
    targets = [x @ np.array([2.0, -1.0, 0.0]) + 0.5 for x in inputs]
    ridge = fit_ridge(inputs, targets)
    assert ridge.predict(np.array([[1.0, 1.0, 1.0]]))[0] == pytest.approx(1.5, abs=1e-2)
    noise = fit_ridge(inputs, [rng.normal(size=30) for _ in inputs])
    assert np.abs(noise.predict(rng.normal(size=(100, 3)))).max() < 0.5


def test_scores_match_a_direct_computation_and_resample_whole_episodes():
    rng = np.random.default_rng(1)
    targets = [np.arange(n) / 10 for n in (8, 12, 20)]
    predictions = [y + rng.normal(scale=0.1, size=y.size) for y in targets]
    constant = 0.7
    result = score(episode_sums(predictions, targets, constant), bootstrap_counts(3, 2000, rng))
    p, y = np.concatenate(predictions), np.concatenate(targets)
    assert result["mse"].value == pytest.approx(np.mean((p - y) ** 2))
    assert result["r2"].value == pytest.approx(1 - np.sum((p - y) ** 2) / np.sum((constant - y) ** 2))
    assert result["pearson"].value == pytest.approx(np.corrcoef(p, y)[0, 1])
    assert result["r2"].low <= result["r2"].value <= result["r2"].high < 1
    counts = bootstrap_counts(3, 50, rng)
    assert counts.shape == (50, 3) and np.all(counts.sum(axis=1) == 3)


def test_split_is_by_episode_with_two_of_each_at_least():
    fit, held = split_episodes(10, 0.3, seed=0)
    assert sorted(fit + held) == list(range(10)) and len(held) == 3
    assert split_episodes(4, 0.9, seed=0)[0].__len__() == 2
    assert len(split_episodes(4, 0.01, seed=0)[1]) == 2


def test_progress_bar_writes_one_line_when_not_on_a_terminal():
    stream = io.StringIO()
    with ProgressBar("playing", 4, stream) as bar:
        for done in range(1, 5):
            bar.update(done, f"{done * 10} steps")
    lines = stream.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("playing [########################] 4/4 40 steps (")


def test_tracker_length_needs_a_tracker_in_the_learner_state(tmp_path):
    with pytest.raises(AnalysisError, match="holds no learner state"):
        tracker_length(tmp_path)
    (tmp_path / LEARNER_STATE).parent.mkdir(parents=True)
    (tmp_path / LEARNER_STATE).write_bytes(pickle.dumps({"optimizer": {}}))
    with pytest.raises(AnalysisError, match="holds no TP tracker"):
        tracker_length(tmp_path)
    (tmp_path / LEARNER_STATE).write_bytes(
        pickle.dumps({"tp_tracker": {"kind": "mean", "window": 100, "lengths": [10.0, 30.0], "total_reported": 7}})
    )
    assert tracker_length(tmp_path).value == 20.0 and tracker_length(tmp_path).episodes == 2


@pytest.mark.parametrize("use_lstm", [False, True], ids=["mlp", "lstm"])
def test_a_real_module_is_recorded_and_refitted_through_its_own_forward(use_lstm):
    """A TP module built from its spec (untrained): what the probe records and refits is what the head computes."""
    from ray.rllib.algorithms.ppo.ppo_catalog import PPOCatalog
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from rl_tp.tp.module import TPPPOTorchRLModule

    env = gym.make("CartPole-v1")
    model_config = {"vf_share_layers": True, "fcnet_hiddens": [8], "use_lstm": use_lstm, "lstm_cell_size": 8}
    torch.manual_seed(0)
    module = RLModuleSpec(
        module_class=TPPPOTorchRLModule,
        observation_space=env.observation_space,
        action_space=env.action_space,
        model_config=model_config,
        catalog_class=PPOCatalog,
    ).build()
    agent = Agent(module, "CartPole-v1", {}, "PPO", has_tp_head=True)
    episodes = record_episodes(agent, 6, explore=True, seed=0)
    first = episodes[0]
    assert first.observations.shape == (first.length, 4) and first.features.shape == (first.length, 8)
    if use_lstm:
        assert first.states.shape == (first.length, 16) and not first.states[0].any()  # h and c, zero at reset
    else:
        assert first.states is None
    replayed = predict_network(ModuleTPOutput(module), [e.observations for e in episodes], sequential=use_lstm)
    for episode, prediction in zip(episodes, replayed, strict=True):
        np.testing.assert_allclose(prediction, episode.predictions, atol=1e-5)
    fresh = fresh_copy(module, seed=1)
    assert type(fresh) is type(module) and not torch.equal(fresh.tp_head.weight, module.tp_head.weight)
    result = probe(episodes, 20.0, lambda: ModuleTPOutput(fresh), sequential=use_lstm, fit_steps=20, resamples=100)
    assert (STATE in result.scores) == use_lstm and result.network_fit.steps == 20


@pytest.fixture(scope="module")
def trial(save_ppo_tp, tmp_path_factory):
    """A trial folder in the runner's layout holding a tiny PPO + TP CartPole checkpoint (one iteration)."""
    trial_dir = tmp_path_factory.mktemp("study") / "PPO_CartPole-v1_00000"
    save_ppo_tp(trial_dir / "checkpoint_000001")
    params = {"algorithm": "PPO", "env": {"id": "CartPole-v1", "config": {}}, "tp": {"coeff": 0.5, "clip": True}}
    (trial_dir / "params.json").write_text(json.dumps(params))
    return trial_dir


def test_probe_command_end_to_end_on_a_real_checkpoint(trial, tmp_path, capsys):
    out = tmp_path / "probe.json"
    argv = [str(trial), "--episodes", "8", "--fit-steps", "200", "--resamples", "300", "--out", str(out)]
    assert probe_cli.main(argv) == 0
    printed = capsys.readouterr()
    checkpoint = trial / "checkpoint_000001"
    assert f"checkpoint: {checkpoint}" in printed.out and "playing [" in printed.err
    record = json.loads(out.read_text())
    assert record["algorithm"] == "PPO" and record["env"] == "CartPole-v1" and record["recurrent"] is False
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", record["commit"])  # the code that made the figures
    assert record["episode_length_mean"] == pytest.approx(tracker_length(checkpoint).value)
    assert record["played"]["episodes"] == 8 and record["fit_target"] == "clipped"
    assert len(record["episodes"]["fit"]) + len(record["episodes"]["held_out"]) == 8
    assert set(record["scores"]) == {ONLINE, FEATURES, FRESH, CONSTANT}  # CartPole's lengths vary: no clock
    assert STATE not in record["ridge_alpha"]
    for name, scores in record["scores"].items():
        for target in ("clipped", "unclipped"):
            r2_score, pearson, mse = (scores[target][m] for m in ("r2", "pearson", "mse"))
            assert r2_score["value"] <= 1 and mse["value"] >= 0
            assert r2_score["ci_low"] <= r2_score["value"] <= r2_score["ci_high"], name
            if name == CONSTANT:
                assert r2_score["value"] == 0 and pearson["value"] is None
            else:
                assert -1 <= pearson["value"] <= 1
    assert 0 < record["fresh_network_fit"]["steps"] <= 200
    steps_held_out = record["played"]["steps"] - sum(record["calibration"]["steps"])
    assert steps_held_out > 0 and len(record["calibration"][FRESH]) == len(record["calibration"]["fraction"])
    assert (tmp_path / "probe.png").read_bytes()[:4] == b"\x89PNG" and record["figure"] == str(tmp_path / "probe.png")


def test_probe_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert probe_cli.main([str(tmp_path), "--episodes", "3"]) == 2
    assert capsys.readouterr().err == "error: --episodes: must be >= 4 (two to fit on, two held out), got 3\n"
    assert probe_cli.main([str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {tmp_path / 'missing'}: does not exist")


def test_probe_command_needs_four_episodes_within_the_step_bound(trial, capsys):
    assert probe_cli.main([str(trial), "--episodes", "6", "--max-env-steps", "5"]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert err == "error: --max-env-steps: only 1 episode(s) were played within 5 steps; the probe needs 4"
