"""A3C's Hogwild path: parameters, optimizer statistics and update counts in shared memory.

On one machine the central learner costs more than it gives: every update is a round trip
through the driver (gradients out, one optimizer step, `ray.put` of the whole state, weights
back), and the profile of issue 51 (benchmarks/RESULTS.md, session 28) found a quarter to a third
of the driver's time moving weights. The paper's A3C (and its authors' code) is Hogwild instead:
every worker applies its own gradients to one set of parameters and optimizer statistics held in
shared memory, lock-free, and nothing waits on anything.

`SharedTraining` is that memory. The driver creates it from its central learner (two files in
`/dev/shm`: float32 parameters and optimizer state, int64 counters) and binds the central
learner's parameters and optimizer state to it, so a checkpoint, evaluation's weights and
`get_state` read the live shared values. Each worker attaches to the same files by name
(`SharedTrainingSpec`, small and picklable) and gets:

- its own local network (the Learner's module, as on the central path): at the start of each
  rollout the shared parameters are copied into it (`pull`), so acting and differentiating use one
  consistent set of weights, as in the authors' code (`model.load_state_dict(shared_model...)`);
- an optimizer of the same class and settings as its Learner's, over the shared parameters, whose
  state tensors are views of the shared statistics: every worker's `step` moves the same Adam (or
  AMSGrad, or RMSProp) moments, as the authors' `SharedAdam`. Two workers stepping at once may
  interleave their writes (Hogwild; Adam's step counter may then miss a count), never tear a
  float;
- one counter slot for its updates and one for its env steps, written by that worker alone, so
  their sums (the weights version and the lr schedule's clock) are exact without a lock. Slot 0
  holds the counts the run started from (a restored checkpoint's).
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import uuid
import weakref
from collections.abc import Iterator

import torch
from ray.rllib.core.learner.learner import Learner

COUNTERS = ("updates", "env_steps")


@dataclasses.dataclass(frozen=True)
class Entry:
    """One tensor in the float file: parameter `param` (its index) or one of its optimizer state tensors."""

    param: int
    key: str  # "param", or the optimizer's state key ("exp_avg", "step", ...)
    offset: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(torch.Size(self.shape).numel())


@dataclasses.dataclass(frozen=True)
class SharedTrainingSpec:
    """What a worker needs to attach: the two files, their layout and the number of counter slots."""

    floats_path: str
    counters_path: str
    entries: tuple[Entry, ...]
    num_floats: int
    num_slots: int


def learner_optimizers(learner: Learner) -> Iterator[torch.optim.Optimizer]:
    """The learner's optimizers in registration order: the same order in every process built from one spec."""
    for module_id in learner.module.keys():
        for _, optimizer in learner.get_optimizers_for_module(module_id):
            yield optimizer


def optimizer_params(learner: Learner) -> list[torch.nn.Parameter]:
    """Every parameter the learner's optimizers step, in their order (the layout's parameter indices)."""
    return [p for optimizer in learner_optimizers(learner) for group in optimizer.param_groups for p in group["params"]]


def _state_shapes(optimizer: torch.optim.Optimizer) -> list[dict[str, tuple[int, ...]]]:
    """The state tensors `optimizer` keeps per parameter, read off a throwaway copy stepped once on zero gradients.

    Torch's optimizers create their state on their first step; asking one is the only way that
    works for every optimizer and setting (AMSGrad's `max_exp_avg_sq`, RMSProp's `square_avg`).
    """
    groups = []
    for group in optimizer.param_groups:
        probes = [torch.zeros_like(p, requires_grad=True) for p in group["params"]]
        for probe in probes:
            probe.grad = torch.zeros_like(probe)
        groups.append({**{k: v for k, v in group.items() if k != "params"}, "params": probes})
    probe_optimizer = type(optimizer)(groups, **optimizer.defaults)
    probe_optimizer.step()
    shapes = []
    for group in probe_optimizer.param_groups:
        for probe in group["params"]:
            state = probe_optimizer.state[probe]
            if any(value.dtype != torch.float32 for value in state.values()) or probe.dtype != torch.float32:
                raise ValueError("A3C's hogwild path holds float32 parameters and optimizer state only")
            shapes.append({key: tuple(value.shape) for key, value in state.items()})
    return shapes


def _layout(learner: Learner) -> tuple[tuple[Entry, ...], int]:
    entries, offset, index = [], 0, 0
    for optimizer in learner_optimizers(learner):
        state_shapes = _state_shapes(optimizer)
        params = [p for group in optimizer.param_groups for p in group["params"]]
        for param, shapes in zip(params, state_shapes, strict=True):
            for key, shape in [("param", tuple(param.shape)), *shapes.items()]:
                entry = Entry(index, key, offset, shape)
                entries.append(entry)
                offset += entry.size
            index += 1
    return tuple(entries), offset


def shared_memory_folder() -> str:
    """`/dev/shm` where the machine has one (memory, not disk), else the temporary folder."""
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else tempfile.gettempdir()


class SharedTraining:
    """Shared parameters, optimizer statistics and counters of one A3C run on one machine."""

    def __init__(self, spec: SharedTrainingSpec) -> None:
        for path in (spec.floats_path, spec.counters_path):
            if not os.path.exists(path):
                raise RuntimeError(
                    f"A3C's hogwild path: {path} is not on this node; update_path='hogwild' needs every "
                    "EnvRunner on the driver's machine (update_path='central' runs on a cluster)"
                )
        self.spec = spec
        self._floats = torch.from_file(spec.floats_path, shared=True, size=spec.num_floats, dtype=torch.float32)
        self._counters = torch.from_file(
            spec.counters_path, shared=True, size=len(COUNTERS) * spec.num_slots, dtype=torch.int64
        ).view(len(COUNTERS), spec.num_slots)
        self._views: dict[tuple[int, str], torch.Tensor] = {
            (e.param, e.key): self._floats[e.offset : e.offset + e.size].view(e.shape) for e in spec.entries
        }

    @classmethod
    def create(cls, learner: Learner, num_slots: int, *, version: int, env_steps: int) -> SharedTraining:
        """New shared memory holding `learner`'s parameters and optimizer state; `learner` is bound to it.

        The files are removed when the returned object is closed or garbage-collected, or the
        process exits.
        """
        entries, num_floats = _layout(learner)
        stem = os.path.join(shared_memory_folder(), f"rl_tp_hogwild_{os.getpid()}_{uuid.uuid4().hex[:12]}")
        spec = SharedTrainingSpec(f"{stem}.f32", f"{stem}.i64", entries, num_floats, num_slots)
        for path, nbytes in [(spec.floats_path, 4 * num_floats), (spec.counters_path, 8 * len(COUNTERS) * num_slots)]:
            with open(path, "wb") as file:
                file.truncate(nbytes)  # Zeros: an optimizer's fresh state, and no update counted yet.
        shared = cls(spec)
        shared._finalizer = weakref.finalize(shared, _remove, spec.floats_path, spec.counters_path)
        shared.load_from(learner, version=version, env_steps=env_steps)
        return shared

    def close(self) -> None:
        """Remove the files (creator only); workers still attached keep their mappings until they exit."""
        finalizer = getattr(self, "_finalizer", None)
        if finalizer is not None:
            finalizer()

    # ---- the driver's central learner ----------------------------------------------------------

    def load_from(self, learner: Learner, *, version: int, env_steps: int) -> None:
        """Copy `learner`'s parameters and optimizer state in, start the counts at `version` / `env_steps`, bind it.

        After a restore (`Algorithm.set_state`) the learner holds the checkpoint's values in
        tensors of its own: they become the shared ones again.
        """
        params = optimizer_params(learner)
        state_of = {}
        for optimizer in learner_optimizers(learner):
            state_of.update(optimizer.state)
        with torch.no_grad():
            for entry in self.spec.entries:
                view = self._views[(entry.param, entry.key)]
                param = params[entry.param]
                if entry.key == "param":
                    view.copy_(param.detach())
                elif entry.key in state_of.get(param, {}):
                    view.copy_(torch.as_tensor(state_of[param][entry.key], dtype=torch.float32).view(entry.shape))
                else:
                    view.zero_()  # No step taken yet: the optimizer's own starting state.
        self._counters.zero_()
        self._counters[0, 0], self._counters[1, 0] = version, env_steps
        self.bind(learner)

    def bind(self, learner: Learner) -> None:
        """`learner`'s parameters and optimizer state become views of the shared memory (same values)."""
        index = 0
        for optimizer in learner_optimizers(learner):
            for group in optimizer.param_groups:
                for param in group["params"]:
                    param.data = self.param_view(index)
                    optimizer.state[param] = self.state_views(index)
                    index += 1

    def param_view(self, index: int) -> torch.Tensor:
        """The shared values of parameter `index` (the layout's order: `optimizer_params`)."""
        return self._views[(index, "param")]

    def state_views(self, index: int) -> dict[str, torch.Tensor]:
        """The shared optimizer state of parameter `index`, keyed as the optimizer keys it."""
        return {e.key: self._views[(index, e.key)] for e in self.spec.entries if e.param == index and e.key != "param"}

    # ---- counts --------------------------------------------------------------------------------

    def version(self) -> int:
        """Updates applied to the shared parameters, the run's start included (the weights version)."""
        return int(self._counters[0].sum())

    def env_steps(self) -> int:
        """Env steps of every rollout applied so far, the run's start included (the lr schedule's clock)."""
        return int(self._counters[1].sum())

    def count(self, slot: int, env_steps: int) -> tuple[int, int]:
        """Count one update of `env_steps` in `slot` (a worker's own); the totals then: version and env steps.

        The totals are exact (each slot has one writer); the version read back is this update's
        unless another worker's landed at the same instant, which then reads the same one.
        """
        self._counters[0, slot] += 1
        self._counters[1, slot] += env_steps
        return self.version(), self.env_steps()


class WorkerOptimizers:
    """A worker's side of `SharedTraining`: its local network pulls the shared weights, its gradients step them.

    One optimizer per Learner optimizer, of the same class and settings, over the shared
    parameters and with the shared state; the Learner's own optimizers never step: they hold the
    lr, which RLlib's schedule sets on them and which each step here copies over.
    """

    def __init__(self, shared: SharedTraining, learner: Learner) -> None:
        self.shared = shared
        self._local = optimizer_params(learner)
        self._shared_params = [
            torch.nn.Parameter(shared.param_view(index), requires_grad=True) for index in range(len(self._local))
        ]
        self._pairs: list[tuple[torch.optim.Optimizer, torch.optim.Optimizer]] = []
        index = 0
        for local_optimizer in learner_optimizers(learner):
            groups = []
            for group in local_optimizer.param_groups:
                params = self._shared_params[index : index + len(group["params"])]
                groups.append({**{k: v for k, v in group.items() if k != "params"}, "params": params})
                index += len(params)
            shared_optimizer = type(local_optimizer)(groups, **local_optimizer.defaults)
            first = index - sum(len(group["params"]) for group in groups)
            for param_index in range(first, index):
                shared_optimizer.state[self._shared_params[param_index]] = shared.state_views(param_index)
            self._pairs.append((local_optimizer, shared_optimizer))

    def pull(self) -> int:
        """Copy the shared parameters into the local network; the weights version they were read at."""
        version = self.shared.version()
        with torch.no_grad():
            torch._foreach_copy_([p.data for p in self._local], [p.data for p in self._shared_params])
        return version

    def step(self, gradients: dict[torch.Tensor, torch.Tensor], *, skip_non_finite: bool) -> bool:
        """One step of the shared optimizers with the local network's `gradients`; False if skipped.

        A parameter with no gradient is not stepped. Non-finite gradients are set to finite values
        (RLlib's default for its own learners, `torch_skip_nan_gradients=False`) or, with
        `skip_non_finite`, the step is skipped.
        """
        grads = []
        for local, shared in zip(self._local, self._shared_params, strict=True):
            shared.grad = gradients.get(local)
            if shared.grad is not None:
                grads.append(shared.grad)
        if grads and not torch.isfinite(torch.nn.utils.get_total_norm(grads)):
            if skip_non_finite:
                return False
            for shared in self._shared_params:
                if shared.grad is not None:
                    shared.grad = torch.nan_to_num(shared.grad)
        for local_optimizer, shared_optimizer in self._pairs:
            groups = zip(local_optimizer.param_groups, shared_optimizer.param_groups, strict=True)
            for local_group, shared_group in groups:
                shared_group["lr"] = local_group["lr"]
            shared_optimizer.step()
        for shared in self._shared_params:
            shared.grad = None
        return True


def _remove(*paths: str) -> None:
    for path in paths:
        try:
            os.remove(path)
        except FileNotFoundError:
            pass
