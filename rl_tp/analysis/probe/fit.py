"""The probe's fitted predictors of the TP target: a ridge regression on recorded vectors, and a network trained on it.

A ridge regression (closed form) on the frozen trunk's features asks whether
the trunk carries the target linearly, whatever the online head made of it;
on a recurrent module's state, whether the memory does. Its penalty is picked
from `RIDGE_ALPHAS` by cross-validation over folds of whole fit episodes (by
episode, as the held-out split), and the regression refitted on all of them.

A fresh network (`fit_network`), trained supervised on (observation, target)
with the TP output's MSE alone, asks whether the target can be read from the
observations at all under this policy: a head that failed to learn it online
may have been starved by the auxiliary weight, or the target may not be there
to learn. Any `torch.nn.Module` mapping observations `[B, T, *obs]` to
predictions `[B, T]` can be fitted; `ModuleTPOutput` makes an RLModule's TP
output one, and `fresh_copy` re-initialises a module from its own
constructor arguments (the same spec, new weights). A recurrent network
(`sequential`) is trained on whole episodes from its initial state, since its
state is part of what it can read the target from; a feed-forward one on
random steps. Training is Adam until the fit loss stops improving (the mean
minibatch loss of a round of `ROUND_STEPS` steps improved on the best round by
less than `MIN_IMPROVEMENT` for `PATIENCE` rounds) or the step cap.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch
import tree
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModule

from rl_tp.tp.columns import TP_PREDICTIONS

RIDGE_ALPHAS = (1e-6, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0)
"""Ridge penalties per fit step, on standardised inputs."""
RIDGE_FOLDS = 4
"""Cross-validation folds of whole fit episodes for the ridge penalty."""
LEARNING_RATE = 1e-3
"""Adam's for the fresh network: a supervised regression converges at 10x the paper's RL rate."""
BATCH_STEPS = 256
"""Steps per minibatch of a feed-forward network."""
SEQUENCE_STEPS = 2048
"""Steps per minibatch of a recurrent network (whole episodes, at least one)."""
PREDICT_STEPS = 4096
"""Steps per forward pass when predicting, so an Atari-sized recording never goes through at once."""
ROUND_STEPS = 100
"""Adam steps per round: the stopping rule compares rounds' mean losses, not single noisy minibatches."""
PATIENCE = 3
"""Rounds without a MIN_IMPROVEMENT gain on the best before training stops."""
MIN_IMPROVEMENT = 0.01
"""Relative gain of a round's mean loss over the best so far that counts as still improving."""


@dataclass(frozen=True)
class Ridge:
    """A fitted ridge regression: the inputs' standardisation, weights, intercept and the penalty chosen."""

    mean: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    intercept: float
    alpha: float

    def predict(self, inputs: np.ndarray) -> np.ndarray:
        return ((inputs - self.mean) / self.scale) @ self.weights + self.intercept


@dataclass(frozen=True)
class _Sums:
    """Sufficient statistics of a least-squares fit: steps, sums of x and y, x'x and x'y."""

    n: float
    x: np.ndarray
    y: float
    xx: np.ndarray
    xy: np.ndarray

    @staticmethod
    def of(inputs: np.ndarray, targets: np.ndarray) -> _Sums:
        return _Sums(len(inputs), inputs.sum(axis=0), float(targets.sum()), inputs.T @ inputs, inputs.T @ targets)

    def __add__(self, other: _Sums) -> _Sums:
        return _Sums(self.n + other.n, self.x + other.x, self.y + other.y, self.xx + other.xx, self.xy + other.xy)

    def __sub__(self, other: _Sums) -> _Sums:
        return _Sums(self.n - other.n, self.x - other.x, self.y - other.y, self.xx - other.xx, self.xy - other.xy)

    def solve(self, alpha: float) -> tuple[np.ndarray, float]:
        """Weights and intercept minimising the squared error plus `alpha * n * |w|^2` (intercept unpenalised)."""
        centred = self.xx - np.outer(self.x, self.x) / self.n
        weights = np.linalg.solve(centred + alpha * self.n * np.eye(len(self.x)), self.xy - self.x * self.y / self.n)
        return weights, (self.y - self.x @ weights) / self.n


def fit_ridge(inputs: Sequence[np.ndarray], targets: Sequence[np.ndarray]) -> Ridge:
    """Ridge regression of the targets on the inputs (`[T, D]` per episode, two episodes at least).

    The penalty is the one of `RIDGE_ALPHAS` with the least error in a
    cross-validation over folds of whole episodes (up to `RIDGE_FOLDS`); the
    sums of each fold are computed once, so every (fold, penalty) pair costs
    one `D x D` solve.
    """
    if len(inputs) < 2:
        raise ValueError(f"a ridge probe needs two fit episodes at least, got {len(inputs)}")
    pooled = np.concatenate(inputs).astype(np.float64)
    mean, scale = pooled.mean(axis=0), pooled.std(axis=0)
    scale[scale == 0] = 1.0
    standard = [(np.asarray(x, dtype=np.float64) - mean) / scale for x in inputs]
    folds = np.array_split(np.arange(len(inputs)), min(RIDGE_FOLDS, len(inputs)))
    held = [(np.concatenate([standard[i] for i in f]), np.concatenate([targets[i] for i in f])) for f in folds]
    sums = [_Sums.of(x, y) for x, y in held]
    total = sum(sums[1:], sums[0])
    errors = []
    for alpha in RIDGE_ALPHAS:
        error = 0.0
        for (x, y), fold in zip(held, sums, strict=True):
            weights, intercept = (total - fold).solve(alpha)
            error += float(((x @ weights + intercept - y) ** 2).sum())
        errors.append(error)
    alpha = RIDGE_ALPHAS[int(np.argmin(errors))]
    weights, intercept = total.solve(alpha)
    return Ridge(mean, scale, weights, float(intercept), alpha)


class ModuleTPOutput(torch.nn.Module):
    """An RLModule's TP output (`forward_train`'s `tp_predictions`) from observations `[B, T, *obs]`.

    A recurrent module starts every sequence from its initial state.
    """

    def __init__(self, module: RLModule) -> None:
        super().__init__()
        self.module = module

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        batch, steps = observations.shape[:2]
        if not self.module.is_stateful():
            flat = observations.reshape(batch * steps, *observations.shape[2:])
            return self.module.forward_train({Columns.OBS: flat})[TP_PREDICTIONS].reshape(batch, steps)
        state = tree.map_structure(
            lambda leaf: torch.as_tensor(leaf).unsqueeze(0).expand(batch, *np.shape(leaf)).contiguous(),
            self.module.get_initial_state(),
        )
        output = self.module.forward_train({Columns.OBS: observations, Columns.STATE_IN: state})
        return output[TP_PREDICTIONS].reshape(batch, steps)


def fresh_copy(module: RLModule, seed: int) -> RLModule:
    """The same module class built from the module's own constructor arguments, with new weights drawn under
    `seed`."""
    args, kwargs = module.get_ctor_args_and_kwargs()
    torch.manual_seed(seed)
    return type(module)(*args, **kwargs)


@dataclass(frozen=True)
class NetworkFit:
    """How a fit ended: optimizer steps taken, why it stopped ("plateau" or "step cap"), the last round's loss."""

    steps: int
    stopped: str
    loss: float


def _padded(episodes: Sequence[np.ndarray], targets: Sequence[np.ndarray]) -> tuple[torch.Tensor, ...]:
    """Episodes `[T_e, *obs]` stacked into `[B, max T, *obs]` with zero padding, their targets and a mask."""
    longest = max(len(e) for e in episodes)
    obs = np.zeros((len(episodes), longest, *episodes[0].shape[1:]), dtype=np.float32)
    target = np.zeros((len(episodes), longest), dtype=np.float32)
    mask = np.zeros((len(episodes), longest), dtype=np.float32)
    for row, (episode, y) in enumerate(zip(episodes, targets, strict=True)):
        obs[row, : len(episode)], target[row, : len(episode)], mask[row, : len(episode)] = episode, y, 1.0
    return torch.from_numpy(obs), torch.from_numpy(target), torch.from_numpy(mask)


def _sequence_batches(
    episodes: Sequence[np.ndarray], targets: Sequence[np.ndarray], rng: np.random.Generator
) -> Callable[[], tuple[torch.Tensor, ...]]:
    """Minibatches of whole episodes, drawn at random up to `SEQUENCE_STEPS` steps (one episode at least)."""

    def draw() -> tuple[torch.Tensor, ...]:
        chosen, total = [], 0
        for index in rng.permutation(len(episodes)):
            if chosen and total + len(episodes[index]) > SEQUENCE_STEPS:
                break
            chosen.append(index)
            total += len(episodes[index])
        return _padded([episodes[i] for i in chosen], [targets[i] for i in chosen])

    return draw


def _step_batches(
    episodes: Sequence[np.ndarray], targets: Sequence[np.ndarray], rng: np.random.Generator
) -> Callable[[], tuple[torch.Tensor, ...]]:
    """Minibatches of `BATCH_STEPS` steps drawn at random from all fit steps, each a sequence of one step."""
    obs = torch.from_numpy(np.concatenate(episodes).astype(np.float32))
    target = torch.from_numpy(np.concatenate(targets).astype(np.float32))

    def draw() -> tuple[torch.Tensor, ...]:
        index = torch.from_numpy(rng.integers(0, len(obs), size=min(BATCH_STEPS, len(obs))))
        return obs[index].unsqueeze(1), target[index].unsqueeze(1), torch.ones(len(index), 1)

    return draw


def fit_network(
    model: torch.nn.Module,
    observations: Sequence[np.ndarray],
    targets: Sequence[np.ndarray],
    *,
    sequential: bool,
    max_steps: int,
    seed: int,
    on_step: Callable[[int, float], None] | None = None,
) -> NetworkFit:
    """Train `model` with Adam on the masked MSE of its output against the targets (per episode: `[T, *obs]`
    and `[T]`), until the fit loss stops improving or `max_steps`; `on_step(step, loss)` after each step."""
    rng = np.random.default_rng(seed)
    draw = (_sequence_batches if sequential else _step_batches)(observations, targets, rng)
    optimizer = torch.optim.Adam(model.parameters(), lr=LEARNING_RATE)
    model.train()
    best, stale, round_losses, step = float("inf"), 0, [], 0
    while step < max_steps:
        obs, target, mask = draw()
        loss = (((model(obs) - target) ** 2) * mask).sum() / mask.sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        step += 1
        round_losses.append(loss.item())
        if on_step is not None:
            on_step(step, round_losses[-1])
        if len(round_losses) == ROUND_STEPS:
            mean = float(np.mean(round_losses))
            round_losses = []
            if not np.isfinite(best) or best - mean > max(MIN_IMPROVEMENT * best, 1e-9):
                best, stale = mean, 0
            else:
                stale += 1
                if stale >= PATIENCE:
                    return NetworkFit(step, "plateau", mean)
    last = float(np.mean(round_losses)) if round_losses else best
    return NetworkFit(step, "step cap", last)


def predict_network(
    model: torch.nn.Module, observations: Sequence[np.ndarray], *, sequential: bool
) -> list[np.ndarray]:
    """The model's prediction at every step of each episode: a recurrent one over the whole episode from its
    initial state, a feed-forward one step by step."""
    model.eval()
    predictions = []
    with torch.no_grad():
        for episode in observations:
            obs = torch.from_numpy(episode.astype(np.float32))
            if sequential:
                predictions.append(model(obs.unsqueeze(0))[0].numpy())
            else:
                chunks = [model(chunk.unsqueeze(1))[:, 0] for chunk in torch.split(obs, PREDICT_STEPS)]
                predictions.append(torch.cat(chunks).numpy())
    return predictions
