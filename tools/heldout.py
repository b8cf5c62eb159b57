"""Held-out check of the controllers on random missions (issue 11, "How it must be
checked"), reproducible.

Flies missions ``start .. start + n - 1`` of ``--seed`` (:func:`quadmanip.sim.missions.
random_missions`, the generator's default distribution) with each controller and its
default gains, judges every run with :func:`quadmanip.control.tuning.judge` (the issue's
hold error: per hold window from 3 s after a target's arrival to the next move's start
or the end, the 5 s after each pick or place left out; lost = more than 1 m off, 5 m on
estimates, at any instant after the first arrival) and prints, per controller:
completed, lost, diverged, the share of missions holding within 2 cm and 0.02 rad, and
the worst-hold distribution (median / 95th percentile / worst, position and rotation).

The missions run in a process pool (``--workers``, default 2; run it under ``nice`` on a
shared machine).  ``--out FILE`` writes every mission's figures and the summaries as
JSON (atomically).  The seeds used by the tuning (``quadmanip tune``: seed 0) must not
be judged here; the recorded check is seed 2000.

Run::

    nice python tools/heldout.py --seed 2000 --missions 200 --controller fmrlc \\
        --controller dflc --controller fbl --out runs/heldout-2000.json
    nice python tools/heldout.py --seed 3000 --missions 20 --estimator dcm \\
        --controller fmrlc --controller dflc --controller fbl
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

import numpy as np

from quadmanip.atomic import write_json
from quadmanip.control.tuning import MissionScore, evaluate
from quadmanip.sim.missions import random_missions

#: Tolerances of the "holds within" share (issue 11).
POS_TOL_M = 0.02
ROT_TOL_RAD = 0.02


def summarise(scores: list[MissionScore]) -> dict[str, Any]:
    """Counts and the worst-hold distribution of one controller's missions.

    Lost or diverged missions enter the distribution as ``inf`` (they hold nothing).
    """
    wp = np.array([s.worst_pos if math.isfinite(s.worst_pos) else math.inf for s in scores])
    wr = np.array([s.worst_rot if math.isfinite(s.worst_rot) else math.inf for s in scores])
    ok = np.array([not s.failed for s in scores])
    with np.errstate(invalid="ignore"):  # percentiles between two inf (lost) entries
        p_pos = [float(np.median(wp)), float(np.percentile(wp, 95)), float(wp.max())]
        p_rot = [float(np.median(wr)), float(np.percentile(wr, 95)), float(wr.max())]
    return {
        "missions": len(scores),
        "completed": int(sum(s.status == "completed" for s in scores)),
        "run_lost": int(sum(s.status == "lost" for s in scores)),
        "lost": int(sum(s.lost for s in scores)),
        "diverged": int(sum(s.status == "diverged" for s in scores)),
        "within_pct": float(100.0 * np.mean(ok & (wp <= POS_TOL_M) & (wr <= ROT_TOL_RAD))),
        "pos_m": p_pos,
        "rot_rad": p_rot,
    }


def _fmt(v: float, unit: str) -> str:
    if not math.isfinite(v):
        return "lost"
    return f"{100 * v:.2f} cm" if unit == "m" else f"{v:.4f} rad"


def _strict(obj: Any) -> Any:
    """``obj`` with every non-finite float as ``None`` (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    return obj


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2000)
    ap.add_argument("--missions", type=int, default=200)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--controller", action="append", choices=("fbl", "dflc", "fmrlc"))
    ap.add_argument("--estimator", choices=("none", "dcm"), default="none")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="JSON file for every mission's figures")
    a = ap.parse_args(argv)
    if a.missions < 1:
        print(f"--missions {a.missions}: must be >= 1", file=sys.stderr)
        return 2
    ctrls = a.controller or ["fmrlc", "dflc", "fbl"]
    missions = random_missions(a.missions, a.seed, start=a.start)
    if a.estimator == "dcm":
        missions = [m.model_copy(update={"estimator": "dcm"}) for m in missions]
    report: dict[str, Any] = {"seed": a.seed, "start": a.start, "missions": a.missions,
                              "estimator": a.estimator, "controllers": {}}
    for c in ctrls:
        t0 = time.perf_counter()
        scores = evaluate(missions, c, None, workers=a.workers)
        s = summarise(scores)
        wall = time.perf_counter() - t0
        bad = [(a.start + i, sc.status, sc.message) for i, sc in enumerate(scores) if sc.failed]
        report["controllers"][c] = {
            "summary": s, "wall_s": wall, "failed": bad,
            "per_mission": [{"index": a.start + i, "status": sc.status, "lost": sc.lost,
                             "worst_pos_m": sc.worst_pos if math.isfinite(sc.worst_pos)
                             else None,
                             "worst_rot_rad": sc.worst_rot if math.isfinite(sc.worst_rot)
                             else None} for i, sc in enumerate(scores)]}
        pm, rm = s["pos_m"], s["rot_rad"]
        print(f"{c}: completed {s['completed']}/{s['missions']}, lost {s['lost']} (run "
              f"{s['run_lost']}), diverged {s['diverged']}, within 2 cm & 0.02 rad "
              f"{s['within_pct']:.1f} %; worst hold position median / p95 / worst "
              f"{' / '.join(_fmt(v, 'm') for v in pm)}; rotation "
              f"{' / '.join(_fmt(v, 'rad') for v in rm)}  ({wall:.0f} s)", flush=True)
        for i, st, msg in bad:
            print(f"  mission {a.seed}/{i}: {st}: {msg}", flush=True)
        if a.out:
            write_json(a.out, _strict(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
