"""Analysis of TP studies: tidy tables from a Tune study folder, the paper's figures, honest statistics.

`python -m rl_tp.analyze STUDY_DIR` and `notebooks/analysis.ipynb` both use
these functions; see the README's "Analysing a study" section.
"""

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.study import Study, load_study

__all__ = ["AnalysisError", "Study", "load_study"]
