"""Analysis of TP studies: tidy tables from a Tune study folder, the paper's figures, honest statistics.

`rl-tp analyze STUDY_DIR` (`rl_tp.cli.analyze`) and `notebooks/analysis.ipynb`
both use these functions, and so do `rl-tp evaluate` (playing a checkpoint:
`rollout`, `evaluation`, `gif`) and `rl-tp probe` (is the TP target readable
under a checkpoint's policy: `probe` and its `probe_*` modules); see
docs/analysis.md.

It reads a study folder from disk, never through Tune or the study file, so
it works on a copied folder.

May import: `rl_tp.recording` (the names and columns of the files a run
writes, and what an episode's `outcome` means), `rl_tp.tp` (the TP head's
prediction column), `rl_tp.envs` (the environments a checkpoint is played
on), `rl_tp` (whose import registers them) and the foundation modules.
"""

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.study import Study, finished_only, load_results

__all__ = ["AnalysisError", "Study", "finished_only", "load_results"]
