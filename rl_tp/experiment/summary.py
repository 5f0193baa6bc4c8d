"""The end-of-study table: per setting, the final return's mean and std over seeds.

A "setting" is every swept key except `tp.coeff` and `seed`; rows of one
setting are listed per TP coefficient, with the difference to the setting's
baseline (coeff 0) when the study has one. The table is also saved as
`summary.csv` in the study folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import pandas as pd

RETURN_KEY = "env_runners/episode_return_mean"
COEFF_KEY = "config/tp/coeff"
SEED_KEY = "config/seed"


def summarize(results: pd.DataFrame, swept: List[str]) -> pd.DataFrame:
    """Aggregate one row per trial (Tune's `ResultGrid.get_dataframe()`) into the summary.

    `swept` lists the flattened config keys (`config/env/id`, ...) that define settings.
    """
    setting_keys = [k for k in swept if k not in (COEFF_KEY, SEED_KEY) and k in results]
    frame = results.copy()
    frame["final_return"] = pd.to_numeric(frame.get(RETURN_KEY), errors="coerce")
    frame["setting"] = frame[setting_keys].astype(str).agg(" ".join, axis=1) if setting_keys else "all"
    grouped = frame.groupby(["setting", COEFF_KEY])["final_return"]
    table = grouped.agg(seeds="count", final_return_mean="mean", final_return_std="std").reset_index()
    table = table.rename(columns={COEFF_KEY: "tp_coeff"})
    baseline = table[table["tp_coeff"] == 0].set_index("setting")["final_return_mean"]
    table["vs_baseline"] = table["final_return_mean"] - table["setting"].map(baseline)
    return table


def write_summary(table: pd.DataFrame, study_dir: Optional[Path]) -> str:
    """Save the table as `summary.csv` (when the folder exists) and return it as text."""
    if study_dir is not None and study_dir.is_dir():
        table.to_csv(study_dir / "summary.csv", index=False)
    return table.to_string(index=False, float_format=lambda v: f"{v:.2f}", na_rep="-")
