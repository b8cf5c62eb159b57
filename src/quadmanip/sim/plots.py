"""Figures mirroring the thesis's: vehicle and end-effector responses (Chapter 5), the
test rigs' responses (Chapter 3, Figures quadrollpitch and quadepexp), and, for a
run on estimates, the estimate against the truth.

Each variable: desired (dashed) against actual; pick and place instants marked.
Matplotlib's non-interactive Agg backend is used: nothing opens a window.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .columns import EE_NAMES  # noqa: E402

if TYPE_CHECKING:
    from .result import SimResult

__all__ = ["plot_result", "plot_overlay", "plot_rig", "plot_estimation", "VEHICLE_PANELS",
           "EE_PANELS"]

#: (column, label, unit) of the vehicle figure, in the thesis's order.
VEHICLE_PANELS: tuple[tuple[str, str, str], ...] = (
    ("X", "X", "m"), ("Y", "Y", "m"), ("Z", "Z", "m"), ("psi", r"$\psi$", "rad"),
    ("theta1", r"$\theta_1$", "rad"), ("theta2", r"$\theta_2$", "rad"),
    ("phi", r"$\phi$", "rad"), ("theta", r"$\theta$", "rad"),
)
EE_PANELS: tuple[tuple[str, str, str], ...] = tuple(
    (n, lab, u) for n, lab, u in zip(
        EE_NAMES, (r"$x_{ee}$", r"$y_{ee}$", r"$z_{ee}$", r"$\phi_{ee}$", r"$\theta_{ee}$",
                   r"$\psi_{ee}$"), ("m", "m", "m", "rad", "rad", "rad"), strict=True))


def _mark_events(ax, result: SimResult) -> None:
    for ev in result.events:
        ax.axvline(ev.t, color="tab:red" if ev.kind == "pick" else "tab:green", lw=0.8,
                   ls=":", alpha=0.8)


def _grid(results: Sequence[SimResult], panels, title: str, path: Path) -> Path:
    n = len(panels)
    ncols = 2
    nrows = (n + 1) // 2
    fig, axes = plt.subplots(nrows, ncols, figsize=(11, 2.3 * nrows), sharex=True,
                             squeeze=False)
    first = results[0]
    for ax, (col, label, unit) in zip(axes.flat, panels, strict=False):
        ax.plot(first.t, first[f"{col}_d"], "k--", lw=1.0, label="desired")
        for r in results:
            lab = r.scenario.controller if len(results) > 1 else "actual"
            ax.plot(r.t, r[col], lw=1.1, label=lab)
        _mark_events(ax, first)
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(alpha=0.3)
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes.flat[0].legend(loc="best", fontsize=8)
    status = "; ".join(f"{r.scenario.controller}: {r.status}" for r in results)
    fig.suptitle(f"{title} — {first.scenario.name} ({status})", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_result(result: SimResult, out_dir: str | Path) -> list[Path]:
    """Write the run's figures into ``out_dir``: ``vehicle.png`` and ``end_effector.png``
    for a mission, ``rig_<rig>.png`` for a rig, and ``estimation.png`` when it flew on
    estimates."""
    out = Path(out_dir)
    if result.scenario.is_rig:
        files = [plot_rig(result, out)]
    else:
        files = [_grid([result], VEHICLE_PANELS, "quadrotor and joints", out / "vehicle.png"),
                 _grid([result], EE_PANELS, "end effector", out / "end_effector.png")]
    if result.sensing is not None:
        files.append(plot_estimation(result, out / "estimation.png"))
    return files


_RIG_ANGLE = {"roll": ("phi", r"$\phi$"), "pitch": ("theta", r"$\theta$"),
              "yaw": ("psi", r"$\psi$")}


def plot_rig(result: SimResult, out_dir: str | Path) -> Path:
    """``rig_<rig>.png``: the rig's response as the thesis plots it (angle in degrees
    against time, with the desired angle), the steady window zoomed with the measured
    oscillation band and the thesis's, and the rotors' PWM."""
    import numpy as np

    sc = result.scenario
    name, label = _RIG_ANGLE[sc.rig]
    s = result.summary()
    t = result.t
    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=False,
                             gridspec_kw={"height_ratios": [2.2, 1.6, 1.2]})
    ax = axes[0]
    ax.plot(t, np.degrees(result[f"{name}_d"]), "k--", lw=1.0, label="desired")
    ax.plot(t, np.degrees(result[f"{name}_est"]), lw=1.1,
            label="estimated (what the board reports)")
    ax.plot(t, np.degrees(result[name]), lw=0.9, alpha=0.8, label="true")
    ax.set_ylabel(f"{label} [deg]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    hold = s["holds"][-1] if s["holds"] else None
    if hold is not None:
        w = t >= hold["band_from_s"]
        ref = result[f"{name}_d"][w]
        ax.plot(t[w], np.degrees(result[f"{name}_est"][w] - ref), lw=1.0,
                label="estimated - desired")
        ax.plot(t[w], np.degrees(result[name][w] - ref), lw=0.9, alpha=0.8,
                label="true - desired")
        b = hold["band_est_deg"]
        ax.axhspan(b["min"], b["max"], color="tab:blue", alpha=0.12,
                   label=f"simulated band {b['min']:+.2f} / {b['max']:+.2f} deg")
        tb = s["thesis_band_deg"]
        if tb is not None:
            for v in (tb["min"], tb["max"]):
                ax.axhline(v, color="tab:red", ls="--", lw=1.0)
            ax.plot([], [], color="tab:red", ls="--",
                    label=f"thesis measured {tb['min']:+.1f} / {tb['max']:+.1f} deg")
        ax.set_title(f"steady window from t = {hold['band_from_s']:g} s", fontsize=9)
    ax.set_ylabel(f"{label} error [deg]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax = axes[2]
    for j in range(4):
        ax.plot(t, result[f"u{j + 1}"], lw=0.8, label=f"rotor {j + 1}")
    ax.set_ylabel("PWM [us]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7, ncol=4)
    fig.suptitle(f"{sc.name}: {sc.rig} rig, attitude FBL PID at {1e3 * sc.sim.control_period:g} "
                 f"ms, estimator {sc.estimator} ({result.status})", fontsize=11)
    fig.tight_layout()
    path = Path(out_dir) / f"rig_{sc.rig}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


_EST_PANELS = (("X", "X", "m", 1.0), ("Y", "Y", "m", 1.0), ("Z", "Z", "m", 1.0),
               ("phi", r"$\phi$", "deg", 57.29577951308232),
               ("theta", r"$\theta$", "deg", 57.29577951308232),
               ("psi", r"$\psi$", "deg", 57.29577951308232))


def plot_estimation(result: SimResult, path: str | Path) -> Path:
    """``estimation.png``: the estimate the controller flew on against the truth (left)
    and its error (right), for X, Y, Z, phi, theta, psi."""
    import numpy as np

    t = result.t
    fig, axes = plt.subplots(len(_EST_PANELS), 2, figsize=(11, 2.0 * len(_EST_PANELS)),
                             sharex=True, squeeze=False)
    for row, (col, label, unit, k) in zip(axes, _EST_PANELS, strict=True):
        row[0].plot(t, k * result[col], lw=1.0, label="true")
        row[0].plot(t, k * result[f"{col}_est"], lw=0.9, alpha=0.8, label="estimate")
        e = result[f"{col}_est"] - result[col]
        if unit == "deg":
            e = np.arctan2(np.sin(e), np.cos(e))
        row[1].plot(t, k * e, lw=0.8, color="tab:red")
        row[0].set_ylabel(f"{label} [{unit}]")
        row[1].set_ylabel(f"error [{unit}]")
        for ax in row:
            ax.grid(alpha=0.3)
            _mark_events(ax, result)
    axes[0, 0].legend(loc="best", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"estimation — {result.scenario.name} ({result.scenario.controller}, "
                 f"seed {result.scenario.sensors.seed})", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def plot_overlay(results: Sequence[SimResult], out_dir: str | Path) -> list[Path]:
    """Overlay several controllers on one scenario: ``compare_vehicle.png``,
    ``compare_end_effector.png``."""
    out = Path(out_dir)
    return [_grid(results, VEHICLE_PANELS, "quadrotor and joints", out / "compare_vehicle.png"),
            _grid(results, EE_PANELS, "end effector", out / "compare_end_effector.png")]
