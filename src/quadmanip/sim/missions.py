"""Random pick-and-place missions, reachable by construction (issue 10, item 3).

>>> from quadmanip.sim.missions import random_missions
>>> missions = random_missions(3, seed=7)          # three Scenario objects
>>> [len(m.target) for m in missions]              # doctest: +SKIP
[2, 4, 1]

A mission starts from hover at the origin with the arm hanging (the scenario's
default ``[initial]``) and visits 1-4 end-effector pose targets; each move is the
thesis's rest-to-rest quintic (Chapter 5, Trajectory Generation) and each arrival is
followed by a hold.  Payloads are picked in one hold and placed in a later one, one at
a time.  Every draw is made from a :class:`numpy.random.Generator` seeded by
``(seed, index)``, so mission ``i`` of seed ``S`` is the same whatever the number of
missions asked for (a training set and a held-out set are two seeds).

Reachability, by construction:

* each pose goes through :func:`~quadmanip.kinematics.solve_ik` (Chapter 4): joint
  limits checked, the singular cases 2/3 (``r13 = r23 = 0``, a level end effector)
  refused, and ``sin(theta1) >= knobs.min_sin_theta1`` so the arm never sits near
  them; ``theta_ee <= pi/2 - 0.1`` keeps the target away from the ZYX singularity of
  the hanging arm (``theta_ee = pi/2``, thesis-notes);
* between two reachable rest configurations every reference variable moves
  monotonically on the same quintic blend (``mission_plan``), so the joint
  references stay inside the limits all along the move.

Speeds: the level planned configuration moves along a straight line in
``(X, Y, Z, psi, theta1, theta2)`` with the blend ``b(s) = 10 s^3 - 15 s^4 + 6 s^5``,
``s = (t - t_start) / T``; the vehicle's peak speed is ``1.875 |dp| / T`` and the
end effector's ``max_s |dp_ee/db| b'(s) / T`` (taken on a grid of the move, with a
0.5 % margin for the grid).  ``T`` is the smallest duration that keeps both at or
below the drawn peak speed, and at least ``min_move_time``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import InputError
from ..kinematics import Unreachable, solve_ik
from ..kinematics._kernels import forward_kinematics_into
from ..params import NAMED_SETS, SystemParams, load_params
from ..params.layout import params_array
from ..state import IPSI, ITH1, ITH2, IX, IY, IZ, NQ
from .scenario import InitialSpec, Scenario
from .summary import EVENT_WINDOW_S

__all__ = ["MissionKnobs", "random_mission", "random_missions", "move_time",
           "peak_speeds"]

_Range = Annotated[tuple[float, float], Field(description="(low, high)")]
_IRange = Annotated[tuple[int, int], Field(description="(low, high), inclusive")]

#: Grid of the normalised move time on which the end-effector speed is taken.
_S_GRID = np.linspace(0.0, 1.0, 401)
#: Margin on the gridded peak speed (the true maximum lies between grid points:
#: measured < 0.01 % off on 10^3 random moves with 401 points).
_GRID_MARGIN = 1.005
_REF_Q = (IX, IY, IZ, IPSI, ITH1, ITH2)


def _blend(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quintic rest-to-rest blend ``b(s)`` and ``db/ds`` (peak 1.875 at ``s = 1/2``)."""
    return s**3 * (10 - 15 * s + 6 * s**2), 30 * s**2 * (1 - s) ** 2


class MissionKnobs(BaseModel):
    """What the random-mission generator draws from (every range ``(low, high)``,
    uniform).  Defaults: issue 10, item 3 (the distribution the controllers are tuned
    and judged on, issue 11).

    Attributes
    ----------
    targets : (int, int)
        Number of pose targets (inclusive).
    distance : (float, float)
        Horizontal distance of a target's end-effector position from the start [m];
        drawn uniformly, the bearing uniformly in ``[-pi, pi)``.
    altitude : (float, float)
        End-effector altitude ``z_ee`` [m].
    phi, theta, psi : (float, float)
        End-effector ZYX angles [rad].
    peak_speed : (float, float)
        Peak speed of each move [m/s], the larger of the vehicle's and the end
        effector's (each move's bound drawn from the range).
    min_move_time : float
        Shortest move [s].
    hold, event_hold : (float, float)
        Hold after each arrival [s]; ``event_hold`` where a pick or place happens.
    event_delay : float
        Earliest pick/place after the arrival [s].
    event_margin : float
        Hold time left after the ``EVENT_WINDOW_S`` (5 s) that follow a pick or place
        [s], so the hold after the event stays measurable.
    payloads : (int, int)
        Number of payloads (inclusive); each needs two holds (pick, then place), so a
        mission with a payload count ``k`` has at least ``2 k`` targets.
    payload_mass : (float, float)
        Payload mass [kg].
    params : str
        Parameter set (a named set or TOML path) whose kinematics and joint limits
        the targets are checked against, and that the scenarios fly.
    controller : {"fbl", "dflc", "fmrlc"}
    min_sin_theta1 : float
        ``sin(theta1)`` at every target at least this (away from the singular IK
        cases 2 and 3).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)
    targets: _IRange = (1, 4)
    distance: _Range = (0.0, 30.0)
    altitude: _Range = (0.5, 25.0)
    phi: _Range = (-1.0, 1.0)
    theta: _Range = (0.1, 1.4)
    psi: _Range = (-math.pi, math.pi)
    peak_speed: _Range = (3.0, 3.0)
    min_move_time: float = Field(4.0, gt=0, le=1e3)
    hold: _Range = (5.0, 15.0)
    event_hold: _Range = (8.0, 15.0)
    event_delay: float = Field(1.0, ge=0, le=1e3)
    event_margin: float = Field(1.0, ge=0, le=1e3)
    payloads: _IRange = (0, 2)
    payload_mass: _Range = (0.05, 0.25)
    params: str = "thesis"
    controller: str = "fbl"
    min_sin_theta1: float = Field(0.05, gt=0, lt=1)

    @model_validator(mode="after")
    def _ranges(self) -> MissionKnobs:
        def rng(name: str, lo_min: float | None = None, lo_open: bool = False,
                hi_max: float | None = None) -> None:
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"{name} = ({lo}, {hi}): low must be <= high")
            if lo_min is not None and (lo < lo_min or (lo_open and lo == lo_min)):
                raise ValueError(f"{name} = ({lo}, {hi}): low must be "
                                 f"{'>' if lo_open else '>='} {lo_min}")
            if hi_max is not None and hi > hi_max:
                raise ValueError(f"{name} = ({lo}, {hi}): high must be <= {hi_max}")

        rng("targets", 1, hi_max=20)
        rng("distance", 0.0, hi_max=1e4)
        rng("altitude", 0.0, lo_open=True, hi_max=1e4)
        rng("phi", -math.pi, hi_max=math.pi)
        # theta_ee < 0 is unreachable (link 2 never above the horizontal, thesis-notes);
        # pi/2 is the hanging arm's ZYX singularity
        rng("theta", 0.0, lo_open=True, hi_max=math.pi / 2 - 0.1)
        rng("psi", -math.pi, hi_max=math.pi)
        rng("peak_speed", 0.0, lo_open=True, hi_max=100.0)
        rng("hold", 0.0, lo_open=True, hi_max=1e4)
        need = self.event_delay + EVENT_WINDOW_S + self.event_margin
        rng("event_hold", need, hi_max=1e4)
        rng("payloads", 0, hi_max=10)
        rng("payload_mass", 0.0, lo_open=True, hi_max=10.0)
        if 2 * self.payloads[0] > self.targets[1]:
            raise ValueError(f"payloads = {self.payloads}: {self.payloads[0]} payloads need "
                             f"{2 * self.payloads[0]} holds, targets allows at most "
                             f"{self.targets[1]}")
        if self.controller not in ("fbl", "dflc", "fmrlc"):
            raise ValueError(f"controller = {self.controller!r}: allowed fbl, dflc, fmrlc")
        if self.params not in NAMED_SETS and not self.params.endswith(".toml"):
            raise ValueError(f"params = {self.params!r}: a named set "
                             f"({', '.join(NAMED_SETS)}) or a .toml file")
        return self

    @classmethod
    def make(cls, **values: Any) -> MissionKnobs:
        """Validated knobs; a bad value raises one-line :class:`InputError`."""
        try:
            return cls.model_validate(values)
        except ValidationError as err:
            msgs = []
            for e in err.errors():
                loc = ".".join(str(p) for p in e["loc"])
                msg = e["msg"].removeprefix("Value error, ")
                msgs.append(f"{loc} = {e.get('input')!r}: {msg}" if loc else msg)
            raise InputError("mission knobs: " + "; ".join(msgs)) from None


@njit(cache=True, error_model="numpy", _nrt=True)
def _ee_path(p, q_from, dq, b, pts):
    """End-effector positions ``pts`` (len(b), 3) along ``q_from + b dq`` (the planned
    joints and body position; compiled: the Python loop was ~3 ms of a gym reset).
    The position only, with the kinematics' scratch allocated once: the pose kernel
    per point (its Euler angles and seven small arrays) was ~120 us of the ~140 us of
    ``move_time``, measured; the positions are the same floating-point operations."""
    q = np.zeros(NQ)
    T = np.empty((4, 4))
    R_ib, R_b1, R_b2 = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    o1, o2 = np.empty(3), np.empty(3)
    for k in range(b.shape[0]):
        for i in _REF_Q:
            q[i] = q_from[i] + b[k] * dq[i]
        forward_kinematics_into(p, q, T, R_ib, R_b1, R_b2, o1, o2)
        for j in range(3):
            pts[k, j] = T[j, 3]


def peak_speeds(params: SystemParams | np.ndarray, q_from: np.ndarray, q_to: np.ndarray,
                T: float = 1.0) -> tuple[float, float]:
    """Peak speeds [m/s] of the vehicle and of the (level, planned) end effector on a
    rest-to-rest quintic move of ``T`` seconds between configurations (8,).

    The end effector's is taken on a 401-point grid of the move (no margin here).
    """
    p = params if isinstance(params, np.ndarray) else params_array(params)
    dq = q_to - q_from
    v_vehicle = 1.875 * float(np.linalg.norm(dq[:3])) / T
    b, _ = _blend(_S_GRID)
    pts = np.empty((_S_GRID.size, 3))
    _ee_path(p, np.asarray(q_from, dtype=float), np.asarray(dq, dtype=float), b, pts)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(_S_GRID)
    return v_vehicle, float(step.max()) / T


def move_time(params: SystemParams | np.ndarray, q_from: np.ndarray, q_to: np.ndarray,
              peak_speed: float, min_time: float) -> float:
    """Shortest rest-to-rest quintic move [s] keeping the vehicle and the end effector at
    or below ``peak_speed`` [m/s] (the gridded end-effector peak with a 0.5 % margin),
    and at least ``min_time`` [s].  Peak speed scales as ``1 / T`` (same path)."""
    v_veh, v_ee = peak_speeds(params, q_from, q_to, 1.0)
    return max(min_time, v_veh / peak_speed, _GRID_MARGIN * v_ee / peak_speed)


def _draw(rng: np.random.Generator, r: tuple[float, float]) -> float:
    lo, hi = r
    return float(lo) if lo == hi else float(rng.uniform(lo, hi))


def _pose(rng: np.random.Generator, knobs: MissionKnobs, params: SystemParams,
          psi_prev: float) -> tuple[list[float], list[float], np.ndarray]:
    for _ in range(200):
        d = _draw(rng, knobs.distance)
        bearing = float(rng.uniform(-math.pi, math.pi))
        pos = [d * math.cos(bearing), d * math.sin(bearing), _draw(rng, knobs.altitude)]
        ori = [_draw(rng, knobs.phi), _draw(rng, knobs.theta), _draw(rng, knobs.psi)]
        try:
            sol = solve_ik(params, pos, ori, psi=psi_prev)
        except Unreachable:
            continue
        if sol.singular or math.sin(sol.q[ITH1]) < knobs.min_sin_theta1:
            continue
        return pos, ori, sol.q
    raise InputError(f"mission knobs phi = {knobs.phi}, theta = {knobs.theta}: no reachable "
                     "end-effector orientation found in 200 draws (joint limits of "
                     f"params {knobs.params!r})")


def random_mission(rng: np.random.Generator, knobs: MissionKnobs | None = None,
                   name: str = "random mission", params: SystemParams | None = None
                   ) -> Scenario:
    """One random mission drawn from ``rng`` (see the module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
    knobs : MissionKnobs, optional
        Default: the issue's distribution.
    name : str
        The scenario's name.
    params : SystemParams, optional
        The loaded ``knobs.params`` (passed to save reloading it).
    """
    kn = knobs if knobs is not None else MissionKnobs()
    par = params if params is not None else load_params(kn.params)
    p_arr = params_array(par)
    n_tg = int(rng.integers(max(kn.targets[0], 2 * kn.payloads[0]), kn.targets[1] + 1))
    n_pl = int(rng.integers(kn.payloads[0], min(kn.payloads[1], n_tg // 2) + 1))
    ev_holds = np.sort(rng.choice(n_tg, size=2 * n_pl, replace=False)) if n_pl else []
    ev_at = {int(h): j for j, h in enumerate(ev_holds)}  # hold -> event number
    masses = [_draw(rng, kn.payload_mass) for _ in range(n_pl)]
    q_now = np.asarray(InitialSpec().q, dtype=float)
    t = 0.0
    targets: list[dict[str, Any]] = []
    ev_t: list[float] = []
    for i in range(n_tg):
        pos, ori, q_goal = _pose(rng, kn, par, float(q_now[IPSI]))
        T = move_time(p_arr, q_now, q_goal, _draw(rng, kn.peak_speed), kn.min_move_time)
        t_arrive = t + T
        targets.append({"t_start": t, "t_arrive": t_arrive, "position": pos,
                        "orientation": ori})
        if i in ev_at:
            H = _draw(rng, kn.event_hold)
            latest = H - EVENT_WINDOW_S - kn.event_margin
            ev_t.append(t_arrive + _draw(rng, (kn.event_delay, latest)))
        else:
            H = _draw(rng, kn.hold)
        t = t_arrive + H
        q_now = q_goal
    payload = [{"mass": masses[j], "pick": ev_t[2 * j], "place": ev_t[2 * j + 1]}
               for j in range(n_pl)]
    data = {"name": name, "duration": t, "controller": kn.controller, "target": targets,
            "payload": payload, "params": {"file": kn.params},
            "sensors": {"seed": int(rng.integers(0, 2**31 - 1))}}
    return Scenario.model_validate(data)


def random_missions(n: int, seed: int = 0, knobs: MissionKnobs | None = None, *,
                    start: int = 0) -> list[Scenario]:
    """Missions ``start .. start + n - 1`` of ``seed`` (each from its own Generator,
    ``numpy.random.default_rng([seed, index])``, so a mission does not depend on ``n``).

    Raises
    ------
    InputError
        ``n < 1``, a negative seed or start, or knobs without a reachable pose.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise InputError(f"missions n = {n!r}: must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"missions seed = {seed!r}: must be an integer >= 0")
    if start < 0:
        raise InputError(f"missions start = {start!r}: must be >= 0")
    kn = knobs if knobs is not None else MissionKnobs()
    par = load_params(kn.params)
    return [random_mission(np.random.default_rng([int(seed), i]), kn,
                           name=f"random mission {seed}/{i}", params=par)
            for i in range(start, start + n)]
