"""Side-by-side comparison of controllers on one scenario (``quadmanip compare``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..state import Q_NAMES
from .columns import EE_NAMES

if TYPE_CHECKING:
    from .result import SimResult

__all__ = ["comparison_markdown"]


def _f(x: float | None, digits: int = 4) -> str:
    return "—" if x is None or x != x else f"{x:.{digits}f}"


def comparison_markdown(results: Sequence[SimResult]) -> str:
    """A markdown report: status, RMS and peak errors of every variable and of the end
    effector, peak deviation after each pick and place, saturation time, and for runs
    on estimates the estimation errors."""
    sums = [r.summary() for r in results]
    names = [s["controller"] for s in sums]
    head = "| figure | " + " | ".join(names) + " |\n|---|" + "---|" * len(names) + "\n"
    rows = []

    def row(label: str, vals: list[str]) -> None:
        rows.append(f"| {label} | " + " | ".join(vals) + " |")

    row("status", [s["status"] for s in sums])
    row("simulated time [s]", [_f(s["sim_time_s"], 2) for s in sums])
    for key, label, unit in (("ee_position", "end-effector position error", "m"),
                             ("ee_orientation", "end-effector orientation error", "rad")):
        row(f"{label} RMS [{unit}]", [_f(s["errors"][key]["rms"]) for s in sums])
        row(f"{label} max [{unit}]", [_f(s["errors"][key]["max"]) for s in sums])
    n_ev = max(len(s["events"]) for s in sums)
    for i in range(n_ev):
        ev0 = next(s["events"][i] for s in sums if len(s["events"]) > i)
        row(f"peak EE position deviation, 5 s after {ev0['kind']} at {ev0['t']:g} s [m]",
            [_f(s["events"][i]["peak_ee_position_deviation"]) if len(s["events"]) > i else "—"
             for s in sums])
        row(f"peak EE orientation deviation, 5 s after {ev0['kind']} at {ev0['t']:g} s [rad]",
            [_f(s["events"][i]["peak_ee_orientation_deviation"]) if len(s["events"]) > i
             else "—" for s in sums])
    row("final hold: mean EE position error [m]",
        [_f(s["final_hold"]["ee_position_error_mean"]) if s["final_hold"] else "—" for s in sums])
    row("final hold: mean EE orientation error [rad]",
        [_f(s["final_hold"]["ee_orientation_error_mean"]) if s["final_hold"] else "—"
         for s in sums])
    row("rotor saturation time [s]", [_f(s["saturation_time_s"]["rotors"], 3) for s in sums])
    row("servo saturation time [s]", [_f(s["saturation_time_s"]["servos"], 3) for s in sums])
    if any(s.get("estimator") == "dcm" for s in sums):
        deg = 57.29577951308232
        for key, label, unit, k in (("attitude", "attitude estimation error", "deg", deg),
                                    ("altitude", "altitude estimation error", "m", 1.0),
                                    ("horizontal", "horizontal estimation error", "m", 1.0)):
            row(f"{label} RMS / max [{unit}]",
                [f"{_f(k * s['estimation'][key]['rms'], 3)} / "
                 f"{_f(k * s['estimation'][key]['max'], 3)}"
                 if s.get("estimator") == "dcm" else "—" for s in sums])
    for name in Q_NAMES + EE_NAMES:
        unit = "m" if name in ("X", "Y", "Z", "x_ee", "y_ee", "z_ee") else "rad"
        row(f"{name} error RMS / max [{unit}]",
            [f"{_f(s['errors'][name]['rms'])} / {_f(s['errors'][name]['max'])}" for s in sums])
    title = f"## {results[0].scenario.name}: controller comparison\n\n"
    return title + head + "\n".join(rows) + "\n"
