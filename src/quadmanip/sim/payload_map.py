"""Payload envelope of a controller: hold error against payload mass and end-effector pitch.

The map's mission (issue 11, "pick map"): from hover at the origin with the arm
hanging, the end effector moves in 10 s to ``(0, 0, 1)`` m with orientation ``(0,
theta_ee, 0)``, holds, picks a payload of mass ``m`` at 16 s and holds it to 30 s.
Each cell is judged by :func:`quadmanip.control.tuning.judge` (hold window 13-30 s
without the 5 s after the pick; lost = more than 1 m off after the arrival, 5 m on
estimates).  A low ``theta_ee`` stretches the arm sideways (joint 1 near 0): the
payload's moment about the body is then largest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .scenario import Scenario

__all__ = ["PayloadMap", "map_scenario", "payload_map", "plot_payload_map"]

#: Default grid: 50-300 g, theta_ee 0.1-1.3 rad.
DEFAULT_MASSES: tuple[float, ...] = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
DEFAULT_PITCHES: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3)
#: Hold error bound a cell must meet to count as held [m, rad].
HELD_POS, HELD_ROT = 0.02, 0.02


def map_scenario(mass: float, theta_ee: float, controller: str,
                 estimator: str = "none") -> Scenario:
    """The map's mission for one cell (module docstring)."""
    return Scenario.model_validate({
        "name": f"payload map {mass * 1e3:.0f} g, theta_ee {theta_ee:.2f} rad",
        "duration": 30.0, "controller": controller, "estimator": estimator,
        "target": [{"t_start": 0.0, "t_arrive": 10.0, "position": [0.0, 0.0, 1.0],
                    "orientation": [0.0, float(theta_ee), 0.0]}],
        "payload": [{"mass": float(mass), "pick": 16.0}]})


@dataclass
class PayloadMap:
    """Results of :func:`payload_map`: ``pos``, ``rot`` (worst hold errors, inf where
    the run failed) and ``lost`` per cell, shape ``(len(masses), len(pitches))``."""

    controller: str
    estimator: str
    masses: np.ndarray
    pitches: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    lost: np.ndarray

    def largest_held(self) -> list[float | None]:
        """Per pitch, the largest mass held within 2 cm and 0.02 rad with every lighter
        mass also held (None: not even the lightest)."""
        out: list[float | None] = []
        for j in range(self.pitches.size):
            best = None
            for i in range(self.masses.size):
                if self.lost[i, j] or self.pos[i, j] > HELD_POS or self.rot[i, j] > HELD_ROT:
                    break
                best = float(self.masses[i])
            out.append(best)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures."""
        def fin(a: np.ndarray) -> list[list[float | None]]:
            return [[float(x) if math.isfinite(x) else None for x in row] for row in a]

        return {"controller": self.controller, "estimator": self.estimator,
                "masses_kg": self.masses.tolist(), "theta_ee_rad": self.pitches.tolist(),
                "worst_hold_pos_m": fin(self.pos), "worst_hold_rot_rad": fin(self.rot),
                "lost": self.lost.tolist(), "largest_held_kg": self.largest_held(),
                "held_bound": {"pos_m": HELD_POS, "rot_rad": HELD_ROT}}


def payload_map(controller: str, masses: Sequence[float] = DEFAULT_MASSES,
                pitches: Sequence[float] = DEFAULT_PITCHES, *, estimator: str = "none",
                gains: dict[str, Any] | None = None, workers: int = 2) -> PayloadMap:
    """Fly every (mass, theta_ee) cell with ``controller`` (one compiled batch over
    ``workers`` threads: :func:`quadmanip.control.tuning.evaluate`)."""
    from ..control.tuning import evaluate

    m = np.asarray(masses, dtype=float)
    th = np.asarray(pitches, dtype=float)
    if m.size == 0 or th.size == 0:
        raise InputError("payload map: masses and pitches must not be empty")
    if np.any(~(m > 0)) or np.any(m > 10):
        raise InputError(f"masses = {m.tolist()}: each must be in (0, 10] kg")
    if np.any(~(th >= 0.05)) or np.any(th > 1.45):
        raise InputError(f"pitches = {th.tolist()}: each must be in [0.05, 1.45] rad "
                         "(away from the level and the hanging singular poses)")
    cells = [map_scenario(mi, tj, controller, estimator) for mi in m for tj in th]
    scores = evaluate(cells, controller, gains, workers=workers)
    shape = (m.size, th.size)
    return PayloadMap(controller, estimator, m, th,
                      np.array([s.worst_pos for s in scores]).reshape(shape),
                      np.array([s.worst_rot for s in scores]).reshape(shape),
                      np.array([s.failed for s in scores]).reshape(shape))


def plot_payload_map(pm: PayloadMap, path: str | Path) -> Path:
    """Heat map of the worst hold position error [cm] (log colour scale), lost cells
    crossed, the 2 cm / 0.02 rad contour of held cells outlined."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    p = Path(path)
    val = np.where(np.isfinite(pm.pos), pm.pos * 100.0, np.nan)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    finite = val[np.isfinite(val)]
    vmin = max(0.05, float(finite.min())) if finite.size else 0.1
    vmax = max(vmin * 10, float(finite.max())) if finite.size else 100.0
    im = ax.imshow(val, origin="lower", aspect="auto", cmap="viridis",
                   norm=LogNorm(vmin=vmin, vmax=vmax),
                   extent=(-0.5, pm.pitches.size - 0.5, -0.5, pm.masses.size - 0.5))
    for i in range(pm.masses.size):
        for j in range(pm.pitches.size):
            if pm.lost[i, j]:
                ax.text(j, i, "lost", ha="center", va="center", color="red", fontsize=8)
            else:
                held = pm.pos[i, j] <= HELD_POS and pm.rot[i, j] <= HELD_ROT
                ax.text(j, i, f"{val[i, j]:.1f}", ha="center", va="center", fontsize=7,
                        color="white" if held else "orange")
    ax.set_xticks(range(pm.pitches.size), [f"{x:.2f}" for x in pm.pitches])
    ax.set_yticks(range(pm.masses.size), [f"{x * 1e3:.0f}" for x in pm.masses])
    ax.set_xlabel(r"end-effector pitch $\theta_{ee}$ [rad]")
    ax.set_ylabel("payload [g]")
    ax.set_title(f"{pm.controller} ({pm.estimator}): worst hold EE error [cm]; white: held "
                 f"within {HELD_POS * 100:.0f} cm & {HELD_ROT} rad")
    fig.colorbar(im, ax=ax, label="worst hold EE position error [cm]")
    fig.tight_layout()
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.stem}.tmp{p.suffix}")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(p)
    return p
