"""The calibration panel pools the final checkpoints of every TP seed, per coefficient, and says how many it holds."""

from pathlib import Path

import numpy as np
import pytest

from rl_tp.analysis import figures, load_results, report
from rl_tp.analysis.calibration import calibrate, calibration_rollouts, pooled_calibration, within_budget
from rl_tp.analysis.rollout import Agent, EpisodeRollout, play


def perfect(length: int) -> EpisodeRollout:
    """An episode whose TP head predicts the true fraction elapsed at every step."""
    return EpisodeRollout(0.0, length, np.arange(length) / length, {})


def collapsed(length: int, value: float = 0.5) -> EpisodeRollout:
    """An episode whose TP head predicts one value whatever the state (a collapsed seed)."""
    return EpisodeRollout(0.0, length, np.full(length, value), {})


def test_pooling_weighs_every_seeds_steps_and_counts_seeds_and_episodes():
    pooled = pooled_calibration([[perfect(100), perfect(100)], [collapsed(100)], []], bins=10)
    assert pooled.seeds == 2 and pooled.episodes == 3  # The seed that played no episode is not counted.
    one = calibrate([perfect(100)], bins=10)
    assert one.seeds == 1 and one.episodes == 1
    assert pooled.counts.tolist() == (3 * one.counts).tolist() and pooled.counts.sum() == 300
    # Per bin: two perfect episodes' steps and one collapsed episode's (0.5), each episode's alike.
    np.testing.assert_allclose(pooled.predicted, (2 * one.predicted + 0.5) / 3)
    # The perfect seed alone would have looked perfect: the pool shows the collapsed one too.
    np.testing.assert_allclose(one.predicted, one.fraction, atol=0.006)
    assert np.abs(pooled.predicted - one.predicted).max() > 0.1


def test_a_rollout_without_a_tp_head_adds_no_seed():
    no_head = EpisodeRollout(0.0, 30, np.zeros(0), {})
    pooled = pooled_calibration([[no_head], [perfect(40)]])
    assert pooled.seeds == 1 and pooled.episodes == 1 and pooled.counts.sum() == 40


@pytest.fixture
def swept_study(make_study):
    """Baseline and two TP coefficients, three seeds each; every trial but TP 1.0 seed 2 has a checkpoint."""
    study_dir = make_study({(c, s): [1.0] * 10 for c in (0.0, 0.5, 1.0) for s in range(3)})
    study = load_results(study_dir)
    study.trials["checkpoint"] = [
        None if (row.tp_coeff, row.seed) == (1.0, 2) else Path(f"/ckpt/{row.tp_coeff}/{row.seed}/checkpoint_000009")
        for row in study.trials.itertuples()
    ]
    return study


def test_every_tp_seeds_final_checkpoint_is_rolled_out_and_pooled_per_coefficient(swept_study, monkeypatch):
    played = []

    def play(module, episodes, explore, seed):
        """Seed 0 of each coefficient has collapsed; its other seeds predict perfectly. Episodes last 20 steps."""
        played.append((module, episodes, explore, seed))
        return [collapsed(20) if module.parent.name == "0" else perfect(20) for _ in range(episodes)]

    monkeypatch.setattr(report, "restore", lambda path: path)
    monkeypatch.setattr(report, "calibration_rollouts", play)
    calibration = report.study_calibration(swept_study, episodes=4, seed=7)

    (setting,) = calibration
    assert sorted(calibration[setting]) == [0.5, 1.0]  # Never the baseline's.
    assert sorted(str(module) for module, *_ in played) == [
        f"/ckpt/{coeff}/{seed}/checkpoint_000009" for coeff, seed in [(0.5, 0), (0.5, 1), (0.5, 2), (1.0, 0), (1.0, 1)]
    ]
    assert {(episodes, explore, seed) for _, episodes, explore, seed in played} == {(4, False, 7)}
    half, one = calibration[setting][0.5], calibration[setting][1.0]
    assert (half.seeds, half.episodes, int(half.counts.sum())) == (3, 12, 3 * 4 * 20)
    assert (one.seeds, one.episodes, int(one.counts.sum())) == (2, 8, 2 * 4 * 20)  # Seed 2 has no checkpoint.
    # The collapsed seed is one of three in the pool at 0.5, one of two at 1.0: its 0.5 pulls the first bin up.
    assert half.predicted[0] == pytest.approx((2 * 0.025 + 0.5) / 3)
    assert one.predicted[0] == pytest.approx((0.025 + 0.5) / 2)

    figure = figures.tp_diagnostics_figure(swept_study, calibration)
    legend = [text.get_text() for text in figure.axes[2].get_legend().get_texts()]
    assert legend == ["perfect", "A3C-TP (λ=0.5): 3 seeds, 12 episodes", "A3C-TP (λ=1): 2 seeds, 8 episodes"]


def test_the_step_budget_stops_between_episodes_and_always_plays_the_first():
    asked = []

    def play_one(index: int) -> EpisodeRollout:
        asked.append(index)
        return perfect(300)

    played = within_budget(play_one, episodes=50, max_steps=1000)
    assert asked == [0, 1, 2, 3] and sum(r.length for r in played) == 1200  # 900 < 1000: a 4th episode starts
    assert len(within_budget(lambda i: perfect(5000), episodes=50, max_steps=1000)) == 1
    assert len(within_budget(lambda i: perfect(10), episodes=3, max_steps=1000)) == 3  # the episodes first
    assert within_budget(lambda i: perfect(10), episodes=0, max_steps=1000) == []


@pytest.fixture(scope="module")
def cartpole_agent() -> Agent:
    """An untrained PPO module on CartPole (episodes of a few dozen steps), built without a checkpoint or Ray."""
    import gymnasium as gym
    from ray.rllib.algorithms.ppo import PPOConfig

    env = gym.make("CartPole-v1")
    spec = PPOConfig().environment("CartPole-v1").get_default_rl_module_spec()
    spec.observation_space, spec.action_space, spec.model_config = env.observation_space, env.action_space, {}
    return Agent(spec.build(), "CartPole-v1", {}, "PPO", has_tp_head=False)


def test_a_checkpoints_calibration_stops_at_the_step_budget_and_otherwise_plays_as_before(cartpole_agent):
    lengths = [r.length for r in calibration_rollouts(cartpole_agent, 50, max_steps=100, explore=True, seed=3)]
    assert len(lengths) < 50 and sum(lengths[:-1]) < 100 <= sum(lengths), lengths
    unbounded = calibration_rollouts(cartpole_agent, 4, max_steps=10**9, explore=True, seed=3)
    assert [r.length for r in unbounded] == [r.length for r in play(cartpole_agent, 4, explore=True, seed=3)]
