"""``quadmanip tune``: tune a controller's gains over random missions
(:mod:`quadmanip.control.tuning`); ``quadmanip envelope``: hold error against payload
and end-effector pitch (:mod:`quadmanip.sim.payload_map`)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from ..errors import InputError
from ..estimation.registry import check_estimator

console = Console(soft_wrap=True)

_TUNABLE = ("dflc", "fmrlc")


def _check(name: str, value: int, lo: int, hi: int | None = None) -> None:
    if value < lo or (hi is not None and value > hi):
        allowed = f">= {lo}" if hi is None else f"{lo}..{hi}"
        raise InputError(f"--{name} {value}: must be {allowed}")


def _figures(scores: list) -> dict[str, float | int]:
    import numpy as np

    wp = np.array([s.worst_pos if math.isfinite(s.worst_pos) else np.inf for s in scores])
    wr = np.array([s.worst_rot if math.isfinite(s.worst_rot) else np.inf for s in scores])
    ok = np.array([not s.failed for s in scores])
    return {"missions": len(scores), "failed": int((~ok).sum()),
            "lost": int(sum(s.lost for s in scores)),
            "diverged": int(sum(s.status == "diverged" for s in scores)),
            "within_2cm_0.02rad_pct": float(100 * np.mean(ok & (wp <= 0.02) & (wr <= 0.02))),
            "hold_pos_median_m": float(np.median(wp)),
            "hold_pos_p95_m": float(np.percentile(wp, 95)), "hold_pos_worst_m": float(wp.max()),
            "hold_rot_median_rad": float(np.median(wr)),
            "hold_rot_p95_rad": float(np.percentile(wr, 95))}


def tune_cmd(
    controller: Annotated[str, typer.Option(help=f"controller to tune ({', '.join(_TUNABLE)})")],
    missions: Annotated[int, typer.Option(help="training missions")] = 20,
    held_out: Annotated[int, typer.Option("--held-out", help="held-out missions")] = 20,
    seed: Annotated[int, typer.Option(help="mission seed: training = missions 0..N-1 of "
                                           "it, held-out = the next ones; also the "
                                           "optimiser's seed")] = 0,
    trials: Annotated[int, typer.Option(help="optimiser trials (trial 0: the defaults)")] = 30,
    workers: Annotated[int, typer.Option(help="threads of the missions' batch")] = 2,
    estimator: Annotated[str, typer.Option(help="none (true state) or dcm (tune on "
                                                "estimates)")] = "none",
    out: Annotated[Path, typer.Option(help="output folder")] = Path("runs/tune"),
) -> None:
    """Tune a fuzzy controller's gains on random missions (optuna TPE); report them on a
    disjoint held-out set; write OUT/gains.toml (load it with [gains] file = "...") and
    OUT/report.json."""
    from ..control.tuning import objective, tune, write_gains_toml

    if controller not in _TUNABLE:
        raise InputError(f"--controller {controller!r}: allowed values are "
                         f"{', '.join(_TUNABLE)}")
    check_estimator(estimator)
    _check("missions", missions, 1)
    _check("held-out", held_out, 1)
    _check("seed", seed, 0)
    _check("trials", trials, 1)
    _check("workers", workers, 1, max(1, os.cpu_count() or 1))
    from ..sim.missions import random_missions

    train = random_missions(missions, seed)
    held = random_missions(held_out, seed, start=missions)
    if estimator == "dcm":
        train = [m.model_copy(update={"estimator": "dcm"}) for m in train]
        held = [m.model_copy(update={"estimator": "dcm"}) for m in held]
    bar = Progress(TextColumn("{task.description}"), BarColumn(),
                   TextColumn("{task.completed}/{task.total}"), TextColumn("{task.fields[best]}"),
                   TimeElapsedColumn(), console=console, transient=True)
    tasks: dict[str, int] = {}

    def progress(stage: str, done: int, total: int, best: float) -> None:
        if not console.is_terminal:  # a log file: one line per step
            extra = "" if math.isnan(best) else f", best J = {best:.4g}"
            console.print(f"{stage}: {done}/{total}{extra}", highlight=False)
            return
        if stage not in tasks:
            tasks[stage] = bar.add_task(stage, total=total, best="")
        bar.update(tasks[stage], completed=done,
                   best="" if math.isnan(best) else f"best J = {best:.3f}")

    with bar:
        res = tune(controller, train, held, trials=trials, seed=seed, workers=workers,
                   estimator=estimator, progress=progress)
    f0, f1 = _figures(res.held_start_scores), _figures(res.held_best_scores)
    header = [f"quadmanip tune --controller {controller} --missions {missions} --held-out "
              f"{held_out} --seed {seed} --trials {trials} --estimator {estimator}",
              "objective J = P95(max(hold pos / 2 cm, hold rot / 0.02 rad)) + 10 x failed",
              f"training missions {seed}/0..{missions - 1}: J {res.train_start:.4g} (start) "
              f"-> {res.train_best:.4g}",
              f"held-out missions {seed}/{missions}..{missions + held_out - 1}: J "
              f"{res.held_start:.4g} (start) -> {res.held_best:.4g}",
              "load with [gains] file = \"<this file>\" (entries beside it override it)"]
    if estimator == "dcm":
        res.gains = {"set": "dcm", **res.gains}
    out.mkdir(parents=True, exist_ok=True)
    gains_path = write_gains_toml(out / "gains.toml", res.gains, header)
    report = {"controller": controller, "estimator": estimator, "seed": seed,
              "training": {"missions": missions, "indices": [0, missions - 1],
                           "J_start": res.train_start, "J_best": res.train_best},
              "held_out": {"missions": held_out, "indices": [missions, missions + held_out - 1],
                           "J_start": res.held_start, "J_best": res.held_best,
                           "start": f0, "best": f1},
              "trials": trials, "factors": res.factors, "gains": res.gains,
              "check_J_best": objective(res.held_best_scores)}
    tmp = out / ".report.json.tmp"
    tmp.write_text(json.dumps(report, indent=2, allow_nan=True) + "\n")
    os.replace(tmp, out / "report.json")
    console.print(f"training J {res.train_start:.4g} -> {res.train_best:.4g}; held-out J "
                  f"{res.held_start:.4g} -> {res.held_best:.4g}")
    for label, f in (("start", f0), ("tuned", f1)):
        console.print(escape(
            f"held-out {label}: failed {f['failed']}/{f['missions']}, within 2 cm & 0.02 rad "
            f"{f['within_2cm_0.02rad_pct']:.0f} %, worst hold median / p95 / worst "
            f"{f['hold_pos_median_m']:.4f} / {f['hold_pos_p95_m']:.4f} / "
            f"{f['hold_pos_worst_m']:.4g} m"))
    console.print(f"  wrote {gains_path}")
    console.print(f"  wrote {out / 'report.json'}")


def envelope_cmd(
    controller: Annotated[str, typer.Option(help="controller (fbl, dflc, fmrlc)")],
    masses: Annotated[str, typer.Option(help="payload masses [kg], comma-separated")] =
        "0.05,0.1,0.15,0.2,0.25,0.3",
    pitches: Annotated[str, typer.Option(help="end-effector pitches theta_ee [rad], "
                                              "comma-separated")] = "0.1,0.3,0.5,0.7,0.9,1.1,1.3",
    estimator: Annotated[str, typer.Option(help="none or dcm")] = "none",
    workers: Annotated[int, typer.Option(help="threads of the missions' batch")] = 2,
    out: Annotated[Path | None, typer.Option(help="output folder (default "
                                                  "runs/envelope-<controller>/)")] = None,
) -> None:
    """Map the worst hold error against payload mass and end-effector pitch (hover, pick at
    16 s); write OUT/envelope.json and OUT/envelope.png."""
    from ..control import CONTROLLERS
    from ..sim.payload_map import payload_map, plot_payload_map

    if controller not in CONTROLLERS:
        raise InputError(f"--controller {controller!r}: allowed values are "
                         f"{', '.join(CONTROLLERS)}")
    check_estimator(estimator)
    _check("workers", workers, 1, max(1, os.cpu_count() or 1))

    def floats(name: str, text: str) -> list[float]:
        try:
            return [float(x) for x in text.split(",") if x.strip()]
        except ValueError:
            raise InputError(f"--{name} {text!r}: must be numbers separated by commas") from None

    m, th = floats("masses", masses), floats("pitches", pitches)
    out_dir = out if out is not None else Path("runs") / f"envelope-{controller}"
    with console.status(f"flying {len(m) * len(th)} cells with {controller}"):
        pm = payload_map(controller, m, th, estimator=estimator, workers=workers)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / ".envelope.json.tmp"
    tmp.write_text(json.dumps(pm.to_dict(), indent=2) + "\n")
    os.replace(tmp, out_dir / "envelope.json")
    fig = plot_payload_map(pm, out_dir / "envelope.png")
    for t, mh in zip(pm.pitches, pm.largest_held(), strict=True):
        console.print(f"theta_ee {t:.2f} rad: largest payload held within 2 cm / 0.02 rad: "
                      + ("none" if mh is None else f"{mh * 1e3:.0f} g"))
    console.print(f"lost cells: {int(pm.lost.sum())} of {pm.lost.size}")
    console.print(f"  wrote {out_dir / 'envelope.json'}")
    console.print(f"  wrote {fig}")
