"""Tuning controller gains over a distribution of missions (``quadmanip tune``).

Procedure (``docs/results.md``, "Tuned gains"):

1. a **training set** of random missions (seed ``S``) and a disjoint **held-out set**
   (seed ``S + 1``, never seen by the optimiser);
2. the search space: one multiplicative factor per gain group (:data:`SEARCH`), in
   ``[1/4, 4]`` on a log scale around the starting gains;
3. **objective** (smaller is better), over the missions of a set: with ``s_i`` =
   ``max(worst hold position error / 2 cm, worst hold orientation error / 0.02 rad)``
   of mission ``i`` (:func:`judge`; ``s_i = FAIL_SCORE`` for a lost or diverged
   mission), ``J = P95(s_i) + FAIL_PENALTY * n_failed``;
4. optuna's TPE sampler (seeded), ``T`` trials; trial 0 is the starting gains;
5. the best training trial is flown on the held-out set, as are the starting gains,
   and both figures are reported.

Hold error (issue 11): the largest end-effector position error and frame rotation
angle over each hold window (from 3 s after a target's arrival to the next move's
start or the end, leaving out the 5 s after each pick or place); a mission is **lost**
when the end effector is more than 1 m (5 m on estimates) from the reference at any
instant after the first target's arrival.

Each set of missions flies as one compiled batch (:func:`quadmanip.sim.iter_batch`,
``workers`` threads, default 2), every run equal to ``simulate()`` of it.
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = [
    "FAIL_PENALTY",
    "FAIL_SCORE",
    "SEARCH",
    "MissionScore",
    "TuneResult",
    "apply_factors",
    "evaluate",
    "judge",
    "judge_log",
    "objective",
    "start_gains",
    "tune",
    "write_gains_toml",
]

#: Score of a lost or diverged mission (``s_i``) and the penalty per such mission.
FAIL_SCORE = 50.0
FAIL_PENALTY = 10.0
#: Hold windows start this long after a target's arrival [s].
HOLD_SETTLE_S = 3.0
#: Window left out after a pick or place [s].
EVENT_EXCLUDE_S = 5.0

#: Gain groups searched per controller: name -> list of (loop, field) sharing one
#: factor (``field`` an index into a DFLC ``(K_e, K_c)`` pair, or an FMRLC loop field).
SEARCH: dict[str, dict[str, list[tuple[str, str | int]]]] = {
    "fmrlc": {
        "z.g_p": [("z", "g_p")], "z.g_ye": [("z", "g_ye"), ("z", "g_yc")],
        "att.g_p": [("phi", "g_p"), ("theta", "g_p")],
        "att.g_ye": [("phi", "g_ye"), ("theta", "g_ye")],
        "att.g_yc": [("phi", "g_yc"), ("theta", "g_yc")],
        "att.g_e": [("phi", "g_e"), ("theta", "g_e"), ("phi", "g_e_max"),
                    ("theta", "g_e_max")],
        "att.g_c": [("phi", "g_c"), ("theta", "g_c"), ("phi", "g_c_max"),
                    ("theta", "g_c_max")],
        "joints.g_p": [("theta1", "g_p"), ("theta2", "g_p")],
        "joints.g_e": [("theta1", "g_e"), ("theta2", "g_e")],
        "joints.g_c": [("theta1", "g_c"), ("theta2", "g_c")],
        "xy.K_e": [("x", 0), ("y", 0)], "xy.K_c": [("x", 1), ("y", 1)],
    },
    "dflc": {
        "xy.K_e": [("x", 0), ("y", 0)], "xy.K_c": [("x", 1), ("y", 1)],
        "z.K_e": [("z", 0)], "z.K_c": [("z", 1)],
        "att.K_e": [("phi", 0), ("theta", 0)], "att.K_c": [("phi", 1), ("theta", 1)],
        "theta1.K_e": [("theta1", 0)], "theta1.K_c": [("theta1", 1)],
        "theta2.K_e": [("theta2", 0)], "theta2.K_c": [("theta2", 1)],
    },
}
_FACTOR_RANGE = (0.25, 4.0)


@dataclass(frozen=True)
class MissionScore:
    """What one mission gave: run status, lost or not, worst hold errors."""

    status: str
    lost: bool
    worst_pos: float
    worst_rot: float
    message: str = ""

    @property
    def failed(self) -> bool:
        """Lost or not completed."""
        return self.lost or self.status != "completed"

    @property
    def score(self) -> float:
        """``s_i`` of the objective."""
        if self.failed or not (math.isfinite(self.worst_pos) and math.isfinite(self.worst_rot)):
            return FAIL_SCORE
        return max(self.worst_pos / 0.02, self.worst_rot / 0.02)


def judge(result: Any) -> MissionScore:
    """The :class:`MissionScore` of a :class:`~quadmanip.sim.SimResult` (module docstring)."""
    return judge_log(result.scenario, result.log, result.status, result.message)


def judge_log(sc: Any, log: np.ndarray, status: str, message: str = "") -> MissionScore:
    """The :class:`MissionScore` of scenario ``sc`` flown to the stored ``log``
    (LOG_COLUMNS rows) with ``status`` (:func:`judge` of a result; a batch run)."""
    from ..sim.columns import COL

    t = log[:, COL["t"]]
    pos = log[:, COL["ee_pos_err"]]
    rot = log[:, COL["ee_rot_err"]]
    lost_radius = 5.0 if sc.estimator == "dcm" else 1.0
    t_first = sc.target[0].t_arrive
    after = t >= t_first
    lost = bool(np.any(~np.isfinite(pos[after])) or np.any(pos[after] > lost_radius))
    events = [p.pick for p in sc.payload] + [p.place for p in sc.payload
                                              if p.place is not None]
    keep = np.ones(t.shape, bool)
    for te in events:
        keep &= ~((t >= te) & (t <= te + EVENT_EXCLUDE_S))
    starts = [tg.t_start for tg in sc.target[1:]] + [None]
    worst_p, worst_r = 0.0, 0.0
    for i, tg in enumerate(sc.target):
        t1 = sc.duration if i == len(sc.target) - 1 else (
            starts[i] if starts[i] is not None else tg.t_arrive)
        w = (t >= tg.t_arrive + HOLD_SETTLE_S) & (t <= t1) & keep
        if w.any():
            worst_p = max(worst_p, float(np.max(pos[w])))
            worst_r = max(worst_r, float(np.max(rot[w])))
    if status != "completed":
        worst_p, worst_r = math.inf, math.inf
    return MissionScore(status, lost, worst_p, worst_r, message)


def _scenario(scenario: Any, controller: str, gains: dict[str, Any] | None) -> Any:
    from ..sim import Scenario

    data = scenario.model_dump()
    data["controller"] = controller
    if gains is not None:
        data["gains"] = gains
    return Scenario.model_validate(data)


def _fly_one(args: tuple[Any, str, dict[str, Any] | None]) -> MissionScore:
    from ..sim import simulate

    sc = _scenario(*args)
    try:
        return judge(simulate(sc))
    except InputError as err:  # a mission the gains cannot be built for
        return MissionScore("diverged", True, math.inf, math.inf, str(err))


def evaluate(scenarios: Sequence[Any], controller: str, gains: dict[str, Any] | None = None,
             *, workers: int = 2, pool: Executor | None = None,
             progress: Callable[[int, int], None] | None = None) -> list[MissionScore]:
    """Fly every scenario with ``controller`` and ``gains`` (``None``: each scenario's own
    ``[gains]``); order kept.

    Without ``pool``: one compiled batch (:func:`quadmanip.sim.iter_batch`) over
    ``workers`` threads, each run judged from its log as it lands (the scores equal
    :func:`judge` of ``simulate()``: the batch's runs equal it bit for bit; a mission
    whose controller cannot be built is scored from ``simulate``'s error, as before).
    With ``pool`` (an executor of processes): one ``simulate()`` per mission in it.
    """
    jobs = [(s, controller, gains) for s in scenarios]
    if not jobs:
        return []
    if pool is None:
        from ..sim.batch import iter_batch

        got: list[MissionScore | None] = [None] * len(jobs)
        done = 0
        for r in iter_batch([_scenario(*j) for j in jobs], threads=max(1, workers),
                            keep_log=True, errors="record"):
            # the log is judged and dropped here: at most a few waves' logs alive
            got[r.index] = (_fly_one(jobs[r.index]) if r.status == "error" else
                            judge_log(r.scenario, r.log, r.status, r.message))
            done += 1
            if progress is not None:
                progress(done, len(jobs))
        return [g for g in got if g is not None]
    out: list[MissionScore] = []
    for r in pool.map(_fly_one, jobs):
        out.append(r)
        if progress is not None:
            progress(len(out), len(jobs))
    return out


def objective(scores: Sequence[MissionScore]) -> float:
    """``J = P95(s_i) + FAIL_PENALTY * n_failed`` (module docstring)."""
    s = np.array([m.score for m in scores])
    return float(np.percentile(s, 95) + FAIL_PENALTY * sum(m.failed for m in scores))


def start_gains(controller: str, estimator: str = "none") -> dict[str, Any]:
    """The starting point of the search: the defaults (the ``"dcm"`` set on estimates),
    as a plain gains mapping."""
    from . import GAINS

    if controller not in SEARCH:
        raise InputError(f"--controller {controller!r}: allowed values are "
                         f"{', '.join(SEARCH)}")
    rec = GAINS[controller](set="dcm") if estimator == "dcm" else GAINS[controller]()
    d = rec.model_dump()
    keep = ("x", "y", "z", "phi", "theta", "psi", "theta1", "theta2")
    if controller == "fmrlc":
        return {k: d[k] for k in keep[2:]} | {"xy": {"x": list(d["xy"]["x"]),
                                                      "y": list(d["xy"]["y"])}}
    return {k: list(d[k]) for k in keep}


def apply_factors(controller: str, base: dict[str, Any],
                  factors: dict[str, float]) -> dict[str, Any]:
    """``base`` with each group of :data:`SEARCH` multiplied by its factor."""
    g = copy.deepcopy(base)
    for name, f in factors.items():
        for loop, fld in SEARCH[controller][name]:
            if loop in ("x", "y") and controller == "fmrlc":
                g["xy"][loop][int(fld)] *= f
            elif isinstance(fld, int):
                g[loop][fld] *= f
            else:
                g[loop][fld] *= f
    return g


@dataclass
class TuneResult:
    """Outcome of :func:`tune`."""

    controller: str
    gains: dict[str, Any]
    factors: dict[str, float]
    train_start: float
    train_best: float
    held_start: float
    held_best: float
    held_start_scores: list[MissionScore]
    held_best_scores: list[MissionScore]
    trials: int


def tune(controller: str, train: Sequence[Any], held_out: Sequence[Any], *, trials: int,
         seed: int, workers: int = 2, estimator: str = "none",
         progress: Callable[[str, int, int, float], None] | None = None) -> TuneResult:
    """Tune ``controller``'s gains on ``train`` and report on ``held_out`` (module
    docstring).  ``progress(stage, done, total, best)`` is called after every trial and
    held-out run."""
    try:
        import optuna
    except ImportError as err:  # pragma: no cover - optuna is a core dependency
        raise InputError("quadmanip tune needs optuna: pip install 'quadmanip[tune]'") from err
    if trials < 1:
        raise InputError(f"trials = {trials}: must be >= 1")
    base = start_gains(controller, estimator)
    names = list(SEARCH[controller])
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({n: 1.0 for n in names})
    lo, hi = _FACTOR_RANGE

    def run(scen: Sequence[Any], gains: dict[str, Any],
            prog: Callable[[int, int], None] | None = None) -> list[MissionScore]:
        # one compiled batch per set over `workers` threads (evaluate)
        return evaluate(scen, controller, gains, workers=workers, progress=prog)

    def trial_fn(trial: Any) -> float:
        f = {n: trial.suggest_float(n, lo, hi, log=True) for n in names}
        return objective(run(train, apply_factors(controller, base, f)))

    def prog(stage: str) -> Callable[[int, int], None]:
        return lambda d, n: progress(stage, d, n, math.nan) if progress else None

    for k in range(trials):
        study.optimize(trial_fn, n_trials=1)
        if progress is not None:
            progress("train", k + 1, trials, study.best_value)
    best_f = {n: float(study.best_params[n]) for n in names}
    best = apply_factors(controller, base, best_f)
    h0 = run(held_out, base, prog("held-out start"))
    h1 = run(held_out, best, prog("held-out best"))
    return TuneResult(controller, best, best_f, float(study.trials[0].value),
                      float(study.best_value), objective(h0), objective(h1), h0, h1, trials)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")


def gains_toml(gains: dict[str, Any], header: Sequence[str] = ()) -> str:
    """A gains mapping as TOML (scalars first, then one table per nested mapping)."""
    lines = [f"# {h}" for h in header]
    flat = {k: v for k, v in gains.items() if not isinstance(v, dict)}
    for k, v in flat.items():
        if v is not None:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in gains.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            for kk, vv in v.items():
                if vv is not None:
                    lines.append(f"{kk} = {_toml_value(vv)}")
    return "\n".join(lines) + "\n"


def write_gains_toml(path: str | Path, gains: dict[str, Any],
                     header: Sequence[str] = ()) -> Path:
    """Write ``gains`` as TOML atomically (temp file beside the target, then rename);
    a scenario loads it with ``[gains] file = "<path>"``."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(gains_toml(gains, header))
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p
