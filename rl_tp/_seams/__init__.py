"""The only places where rl_tp reaches into Ray's, RLlib's and Tune's private internals.

Everything else in rl_tp uses their public API. Where a feature needs
something those libraries keep private (A3C's per-worker requests, its lean
sampler, `progress.csv` on a resumed trial, ...), the access sits in one small
function here, one module per dependency:

- `rl_tp._seams.rllib`: RLlib (AlgorithmConfig, Learner, EnvRunner, RLModule,
  EnvRunnerGroup, Algorithm);
- `rl_tp._seams.tune`: Ray Tune;
- `rl_tp._seams.ray_core`: Ray core (logging, authentication).

Each function's comment names the public API it stands in for, or says that
none exists and why the public one does not do. `tests/test_seams.py` checks
on the installed Ray that every private name these modules rely on still
exists and still means what they assume, and names it when an upgrade removed
it (docs/dependencies.md: how to check an upgrade).

The modules import only their dependency and the standard library, so any
part of rl_tp may import them.

May import: nothing of rl_tp (a foundation module).
"""
