"""`A3CConfig`: the settings of the paper's asynchronous advantage actor-critic.

Defaults follow the A3C-TP paper and its authors' code: `t_max = 20` steps per
rollout, Adam with learning rate 1e-4, gamma 0.99,
`L = policy + 0.5 * value - 0.01 * entropy` with each term summed over the
rollout's steps (`loss_reduction="sum"`; docs/a3c.md).
One env per EnvRunner (each worker is one of the paper's actor-learner
threads); the central learner lives on the driver (`num_learners = 0`).
"""

from __future__ import annotations

import numbers
from typing import Literal, get_args

from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.connectors.learner import AddOneTsToEpisodesAndTruncate
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from rl_tp._seams.rllib import config_error, user_env_runner_connectors
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.algorithms.a3c.learner import LOSS_REDUCTIONS
from rl_tp.algorithms.a3c.returns import AddNStepReturns
from rl_tp.models.box_policy import BOX_POLICY_KEY, DIAG_GAUSSIAN, BoxPolicyCatalog, check_box_policy

OPTIMIZERS = ("adam", "adam_amsgrad", "rmsprop_shared")
UpdatePath = Literal["central", "hogwild"]
UPDATE_PATHS = get_args(UpdatePath)


class A3CConfig(AlgorithmConfig):
    """Configuration of `A3C`.

    Example:
        >>> config = A3CConfig().environment("CartPole-v1").env_runners(num_env_runners=2)
        >>> algo = config.build_algo()
    """

    def __init__(self, algo_class=None) -> None:
        from rl_tp.algorithms.a3c.algorithm import A3C

        super().__init__(algo_class=algo_class or A3C)
        self.rollout_fragment_length = 20  # t_max
        self.batch_mode = "truncate_episodes"
        self.num_envs_per_env_runner = 1
        self.num_env_runners = 2
        self.num_learners = 0
        self.env_runner_cls = A3CEnvRunner
        self.lr = 1e-4
        self.gamma = 0.99
        # No gradient clipping, as the authors' code: Adam (and RMSProp) divide each step by the
        # gradient's running scale, so one large rollout gradient moves no weight by more than a few
        # lr. Under the summed loss a clip of 40 (rl-tp's default up to session 8) would bind far
        # more often than it did on the mean loss it was set for. `grad_clip=40.0` restores it.
        self.grad_clip = None
        self.grad_clip_by = "global_norm"
        self.min_time_s_per_iteration = 10
        # A short health probe: while a crashed worker restarts, the others keep being served.
        self.env_runner_health_probe_timeout_s = 0.05
        # A3C-specific.
        self.vf_loss_coeff = 0.5
        self.entropy_coeff = 0.01
        self.loss_reduction = "sum"
        self.optimizer = "adam"
        self.rmsprop_alpha = 0.99
        self.rmsprop_epsilon = 0.1
        self.wait_timeout_s = 0.1
        self.update_log_window = 1000
        self.metrics_report_interval_s = 0.25
        self.num_torch_threads = 1
        self.update_path = "central"

    @property
    def t_max(self) -> int:
        """Steps per worker rollout (= `rollout_fragment_length`)."""
        return self.rollout_fragment_length

    def training(
        self,
        *,
        t_max: int | None = NotProvided,
        vf_loss_coeff: float | None = NotProvided,
        entropy_coeff: float | None = NotProvided,
        loss_reduction: str | None = NotProvided,
        optimizer: str | None = NotProvided,
        rmsprop_alpha: float | None = NotProvided,
        rmsprop_epsilon: float | None = NotProvided,
        wait_timeout_s: float | None = NotProvided,
        update_log_window: int | None = NotProvided,
        metrics_report_interval_s: float | None = NotProvided,
        num_torch_threads: int | None = NotProvided,
        update_path: UpdatePath = NotProvided,
        **kwargs,
    ) -> A3CConfig:
        """A3C settings (plus `AlgorithmConfig.training`'s: `lr`, `gamma`, `grad_clip`, ...).

        Args:
            t_max: Env steps per rollout and gradient (sets `rollout_fragment_length`).
            vf_loss_coeff: Weight of the value loss (0.5).
            entropy_coeff: Weight of the entropy bonus (0.01); a number, not a schedule.
            loss_reduction: "sum" (default, the A3C-TP authors' code): the policy, value
                (`0.5 * (R - V)^2`) and entropy terms summed over each env's steps of the
                rollout, averaged over the worker's K envs; "mean": each term averaged over
                the rollout's steps, value `(R - V)^2` (rl-tp up to session 8). lambda_TP is in
                the paper's units under both (`rl_tp.tp.units`).
            optimizer: "adam" (default), "adam_amsgrad" (Adam's AMSGrad variant, as the
                authors' continuous A3C-TP code runs it: each step divides by the running
                maximum of the squared-gradient average rather than the average itself) or
                "rmsprop_shared" (RMSProp whose statistics, held by the central learner, are
                shared by all workers).
            rmsprop_alpha, rmsprop_epsilon: RMSProp decay (0.99) and epsilon (0.1).
            wait_timeout_s: Longest the driver blocks waiting for any worker's gradients
                before handing control back to RLlib's iteration loop (0.1 s).
            update_log_window: How many per-update records (`a3c/updates`) results keep.
            metrics_report_interval_s: Shortest time between two reports of a worker's EnvRunner
                and Learner metrics (0.25 s). A worker reduces its metrics and sends them
                with its gradients only once this much time has passed since its last
                report; in between they accumulate on the worker (counters add up,
                windowed means keep their windows). Reducing RLlib's metrics and
                aggregating them on the driver cost 2-3 ms per update, as much as a
                CartPole rollout's gradient. 0 reports with every update.
            num_torch_threads: Torch intra-op threads of each worker and of the driver
                process holding the central learner (1: each worker is one single-threaded
                actor-learner; A3C's per-rollout tensors are too small to gain from more,
                and extra threads oversubscribe the CPUs). None leaves torch's default.
            update_path: Who steps the parameters. "central" (default): the central learner on
                the driver applies each worker's gradients and sends it the new weights (works
                on a cluster). "hogwild": parameters and optimizer state live in shared memory
                on the driver's machine and every worker steps them itself, lock-free, as the
                paper's A3C (`hogwild.py`); every EnvRunner must run on the driver's node.
                docs/a3c.md says which is faster where.
        """
        super().training(**kwargs)
        if t_max is not NotProvided:
            self.rollout_fragment_length = t_max
        for name, value in [
            ("vf_loss_coeff", vf_loss_coeff),
            ("entropy_coeff", entropy_coeff),
            ("loss_reduction", loss_reduction),
            ("optimizer", optimizer),
            ("rmsprop_alpha", rmsprop_alpha),
            ("rmsprop_epsilon", rmsprop_epsilon),
            ("wait_timeout_s", wait_timeout_s),
            ("update_log_window", update_log_window),
            ("metrics_report_interval_s", metrics_report_interval_s),
            ("num_torch_threads", num_torch_threads),
            ("update_path", update_path),
        ]:
            if value is not NotProvided:
                setattr(self, name, value)
        return self

    def validate(self) -> None:
        super().validate()
        if self.optimizer not in OPTIMIZERS:
            config_error(self, f"A3C optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")
        try:  # The catalog's own check, before any module is built (a study refuses it before Ray starts).
            check_box_policy(self.model_config.get(BOX_POLICY_KEY, DIAG_GAUSSIAN))
        except ValueError as error:
            config_error(self, f"model_config's {error}")
        if self.update_path not in UPDATE_PATHS:
            config_error(self, f"A3C update_path must be one of {UPDATE_PATHS}, got {self.update_path!r}")
        if self.loss_reduction not in LOSS_REDUCTIONS:
            config_error(self, f"A3C loss_reduction must be one of {LOSS_REDUCTIONS}, got {self.loss_reduction!r}")
        # The workers' loss reads entropy_coeff as a number and knows no env-step count to schedule it by.
        if isinstance(self.entropy_coeff, bool) or not isinstance(self.entropy_coeff, numbers.Real):
            config_error(
                self,
                f"A3C's entropy_coeff must be a number (only lr takes a [[t, value], ...] schedule), "
                f"got {self.entropy_coeff!r}",
            )
        if self.in_evaluation:
            return  # Evaluation EnvRunners only sample; the worker checks below do not apply.
        if self.num_env_runners < 1:
            config_error(
                self, "A3C needs at least one remote EnvRunner (num_env_runners >= 1): workers compute the gradients"
            )
        if self.num_learners != 0:
            config_error(self, "A3C's central learner runs on the driver: set num_learners=0")
        if not isinstance(self.num_envs_per_env_runner, int) or self.num_envs_per_env_runner < 1:
            config_error(
                self, f"num_envs_per_env_runner (K) must be an integer >= 1, got {self.num_envs_per_env_runner!r}"
            )
        if any(factory is not None for factory in user_env_runner_connectors(self)):
            config_error(
                self,
                "A3C's lean sampler feeds observations straight to the module and actions straight to the env: "
                "it runs no env-to-module or module-to-env connector; preprocess in the env (gymnasium wrappers)",
            )
        if self.batch_mode != "truncate_episodes":
            config_error(self, "A3C rollouts are t_max-step fragments: batch_mode must be 'truncate_episodes'")
        if not isinstance(self.rollout_fragment_length, int) or self.rollout_fragment_length < 1:
            config_error(
                self, f"t_max (rollout_fragment_length) must be an integer >= 1, got {self.rollout_fragment_length!r}"
            )
        if not issubclass(self.env_runner_cls or object, A3CEnvRunner):
            config_error(self, "A3C needs an A3CEnvRunner (sub)class as env_runner_cls: workers compute gradients")
        requests = self.max_requests_in_flight_per_env_runner
        if not isinstance(requests, int) or isinstance(requests, bool) or requests < 1:
            config_error(
                self,
                "A3C's max_requests_in_flight_per_env_runner must be an integer >= 1 (1: the paper's A3C; "
                f"2: a worker holds its next request, no idle round trip), got {requests!r}",
            )
        if self.wait_timeout_s <= 0:
            config_error(self, "wait_timeout_s must be > 0 (0 would busy-spin the driver)")
        interval = self.metrics_report_interval_s
        if isinstance(interval, bool) or not isinstance(interval, (int, float)) or not interval >= 0:
            config_error(self, f"metrics_report_interval_s must be a number of seconds >= 0, got {interval!r}")

    def get_default_learner_class(self):
        from rl_tp.algorithms.a3c.learner import A3CTorchLearner

        return A3CTorchLearner

    def get_default_rl_module_spec(self) -> RLModuleSpec:
        from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule

        # RLlib's actor-critic catalog plus the model config's `box_policy` choice for Box actions
        # (`rl_tp.models.box_policy`; the network presets have it too).
        return RLModuleSpec(module_class=DefaultPPOTorchRLModule, catalog_class=BoxPolicyCatalog)

    @property
    def model_config(self):
        """RLlib's model config, with A3C's defaults under the user's settings.

        A shared trunk (the paper's network, which TP also needs) and, for a recurrent network,
        `max_seq_len = t_max + 1`: one rollout is one truncated-BPTT sequence, whose start state
        the sampler carried over from the previous rollout, plus the one bootstrap step the
        learner connector appends to each chunk. With `t_max` alone, every full chunk's
        bootstrap step would start a second sequence of its own, zero-padded to `t_max` steps:
        twice the forward and backward work for the same loss. (RLlib's learner connector needs
        `max_seq_len` for any stateful module and has no default of its own.) RLlib's own
        configs put such defaults in the private `_model_config_auto_includes`; this is the
        same merge on the public property, which is what RLlib reads.
        """
        return {"vf_share_layers": True, "max_seq_len": self.t_max + 1} | super().model_config

    def build_learner_connector(self, input_observation_space, input_action_space, device=None):
        pipeline = super().build_learner_connector(input_observation_space, input_action_space, device)
        if self.add_default_connectors_to_learner_pipeline:
            # One artificial step per chunk gives V(s_T) for bootstrapping (masked out of the loss).
            pipeline.prepend(AddOneTsToEpisodesAndTruncate())
            pipeline.append(AddNStepReturns(gamma=self.gamma))
        return pipeline
