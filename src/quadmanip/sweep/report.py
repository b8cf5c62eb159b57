"""The summary table and figures of a sweep's ``runs.parquet``.

* ``summary.md``: runs per status, the worst hold (largest end-effector position and
  orientation error over a run's holds) as median / 95th percentile / worst, and the
  same per grid cell with its success rate (runs completed / runs);
* ``hold_error_vs_<key>.png``: the worst hold position error of each run against each
  numeric swept key (log scale; runs that did not complete marked apart);
* ``success_rate.png``: runs completed per grid cell (when the sweep has a grid).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import atomic_path

__all__ = ["HOLD_POS", "HOLD_ROT", "plot_runs", "summary_markdown"]

HOLD_POS = "worst_hold.ee_position_error_max"
HOLD_ROT = "worst_hold.ee_orientation_error_max"


def _q(x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "-"
    return (f"{np.median(x):.4g} / {np.percentile(x, 95):.4g} / {np.max(x):.4g}")


def summary_markdown(df: Any, keys: Sequence[str], title: str = "sweep") -> str:
    """Markdown summary of the runs (see the module docstring)."""
    lines = [f"# {title}", "", f"{len(df)} runs: " + ", ".join(
        f"{k} {v}" for k, v in df["status"].value_counts().items()), ""]
    if HOLD_POS in df:
        lines += ["| | worst hold position [m] median / 95th pct / worst | worst hold "
                  "orientation [rad] median / 95th pct / worst |", "|---|---|---|",
                  f"| all runs | {_q(df[HOLD_POS].to_numpy(float))} | "
                  f"{_q(df[HOLD_ROT].to_numpy(float))} |", ""]
    grid_keys = [k for k in keys if k in df and df.groupby("cell")[k].nunique().max() == 1
                 and df["cell"].nunique() > 1]
    if grid_keys and HOLD_POS in df:
        lines += ["| cell | " + " | ".join(grid_keys) + " | runs | completed | worst hold "
                  "position [m] median / 95th pct / worst |",
                  "|---" * (len(grid_keys) + 4) + "|"]
        for cell, g in df.groupby("cell", sort=True):
            vals = " | ".join(str(g[k].iloc[0]) for k in grid_keys)
            ok = int((g["status"] == "completed").sum())
            lines.append(f"| {cell} | {vals} | {len(g)} | {ok / len(g):.0%} | "
                         f"{_q(g[HOLD_POS].to_numpy(float))} |")
        lines.append("")
    return "\n".join(lines)


def _slug(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", key).strip("_")


def plot_runs(df: Any, keys: Sequence[str], out_dir: str | Path) -> list[Path]:
    """Write the figures (see the module docstring); returns their paths."""
    import matplotlib
    from pandas.api.types import is_bool_dtype, is_numeric_dtype

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    written: list[Path] = []
    if HOLD_POS not in df:
        return written
    ok = (df["status"] == "completed").to_numpy()
    y = df[HOLD_POS].to_numpy(float)
    for key in keys:
        if key not in df or not is_numeric_dtype(df[key]) or is_bool_dtype(df[key]):
            continue
        x = df[key].to_numpy(float)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.scatter(x[ok], y[ok], s=12, label="completed")
        if (~ok).any():
            ax.scatter(x[~ok], np.where(np.isfinite(y[~ok]), y[~ok], np.nanmax(y, initial=1.0)),
                       s=18, marker="x", color="C3", label="not completed")
        ax.set_yscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel("worst hold end-effector position error (m)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        path = out / f"hold_error_vs_{_slug(key)}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)
        written.append(path)
    if df["cell"].nunique() > 1:
        rate = df.groupby("cell")["status"].apply(lambda s: float((s == "completed").mean()))
        fig, ax = plt.subplots(figsize=(max(4.0, 0.35 * len(rate) + 2), 3.5))
        ax.bar(rate.index.to_numpy(), rate.to_numpy())
        ax.set_xlabel("grid cell (summary.md lists the values)")
        ax.set_ylabel("success rate (completed / runs)")
        ax.set_ylim(0, 1.05)
        fig.tight_layout()
        path = out / "success_rate.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)
        written.append(path)
    return written

