"""Learning sanity: A3C solves CartPole's first milestone (mean return >= 100) within 150k steps."""

MAX_ENV_STEPS = 150_000
TARGET_RETURN = 100.0


def test_a3c_reaches_return_100_on_cartpole_within_150k_steps(ray_session, cartpole_config):
    # The paper's lr (1e-4) is tuned for Atari; CartPole with 2 workers needs a larger step.
    algo = cartpole_config(seconds_per_iteration=2.0, hidden=64).training(lr=3e-3).build_algo()
    best, steps = float("-inf"), 0
    try:
        while steps < MAX_ENV_STEPS and best < TARGET_RETURN:
            result = algo.train()
            steps = result["num_env_steps_sampled_lifetime"]
            best = max(best, result["env_runners"].get("episode_return_mean", float("-inf")))
    finally:
        algo.stop()
    print(f"A3C CartPole: best mean return {best:.1f} after {steps} env steps")
    assert best >= TARGET_RETURN, f"best mean return {best:.1f} after {steps} env steps"
