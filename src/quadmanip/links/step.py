"""The closed-loop plant: the simulator stepping in real time under the links' commands.

:class:`StepPlant` is the :class:`~quadmanip.links.plant.PlantSource` the virtual
devices run on when the vehicle must respond: a thread steps
:class:`quadmanip.sim.engine.Engine` (``external=True``) one control sample per
control period of plant time (wall time times ``time_scale``), with the command

- **rotors**: the ESC pulses of the last MSP_SET_MOTOR turned into
  ``[T, tau1, tau2, tau3]`` by the allocation's rotor model
  (:func:`quadmanip.allocation.rotor_wrench`, the scenario's ``sim.rotor_model``);
  the engine's allocator maps that wrench back to the same pulses (it inverts the
  same model), so the rotors see what the ESCs were sent, saturation included;
- **joints**: the SSC-32's outputs (:meth:`ServoBank.pulse_us` at the engine's time,
  channels :attr:`ServoModel.channels`) turned into joint set-points
  (:func:`~quadmanip.links.ssc32.pulse_to_angle` plus the middle of each joint's
  range), and into joint torques by :class:`ServoModel`.

Assumptions, stated because the thesis gives no servo model and no ESC dynamics:

- a hobby servo is a position loop with a torque limit; here a PD law,
  ``tau = clip(Kp (theta_d - theta) - Kd theta_dot, +-tau_max)`` with ``tau_max`` the
  arm record's ``tau1_max``/``tau2_max`` (HS-5485HB 0.63 N m, HS-422 0.32 N m).  ``Kp``
  puts the torque limit at ``saturation_error`` (default 5 deg, a hobby servo's
  proportional band is a few degrees); ``Kd`` gives damping ratio ``zeta`` (default 1)
  on the joint's own inertia about its axis with the outer links straight (slender rods,
  Eq. Iii).  These two numbers are the assumption, not a fit: no servo recording exists.
- the ESCs follow their pulse within a control period (no motor lag beyond the rotor
  model's); until the first MSP_SET_MOTOR arrives the rotors carry the vehicle's weight
  (the engine's "inputs held before t = 0"): the plant has no ground yet, so a vehicle
  waiting for its flight software would otherwise fall through the floor;
- until the SSC-32 has commanded a joint's channel the servo holds the joint's initial
  angle (a powered servo holds where it is).

The engine runs sample ``k`` once plant time reaches ``(k + 1) Tc``, so the state it
returns is never from the future; a sample started more than one period late is
counted in :attr:`StepPlant.late_steps`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..params import SystemParams
from ..signals import LM_U, STATUS_OK
from ..state import ITH1, ITH2, NQ, NU, NV, UJ1, UJ2, UT
from .plant import PlantTruth, _ClockedPlant
from .ssc32 import N_CHANNELS, pulse_to_angle

__all__ = ["ServoModel", "StepPlant"]


@dataclass(frozen=True)
class ServoModel:
    """PD position servo with the record's torque limit (see the module docstring).

    Parameters
    ----------
    saturation_error : float
        Angle error [rad] at which the proportional torque reaches ``tau_max``.
    zeta : float
        Damping ratio of the linearised joint (own inertia, outer links straight).
    channels : tuple of int
        SSC-32 channels of joint 1 and joint 2.
    """

    saturation_error: float = math.radians(5.0)
    zeta: float = 1.0
    channels: tuple[int, int] = (0, 1)

    def __post_init__(self) -> None:
        if not (0 < self.saturation_error < math.pi and math.isfinite(self.saturation_error)):
            raise InputError(f"saturation_error = {self.saturation_error}: must be in (0, pi) rad")
        if not (0 <= self.zeta < 10):
            raise InputError(f"zeta = {self.zeta}: must be in [0, 10)")
        if len(self.channels) != 2 or len(set(self.channels)) != 2 or not all(
                0 <= c < N_CHANNELS for c in self.channels):
            raise InputError(f"channels = {self.channels}: two distinct channels 0-31")

    def gains(self, params: SystemParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Kp, Kd, tau_max)`` (2,) each, for joints 1 and 2 of ``params.arm``."""
        a = params.arm
        tau_max = np.array([a.tau1_max, a.tau2_max])
        # inertia about each joint axis, outer links straight (rods, Eq. Iii)
        i1 = a.m1 * a.L1**2 / 3 + a.m2 * (a.L1**2 + a.L1 * a.L2 + a.L2**2 / 3)
        i2 = a.m2 * a.L2**2 / 3
        kp = tau_max / self.saturation_error
        kd = 2 * self.zeta * np.sqrt(kp * np.array([i1, i2]))
        return kp, kd, tau_max

    @staticmethod
    def zero_offsets(params: SystemParams) -> np.ndarray:
        """Joint angle [rad] at the 1500 us centre pulse: the middle of each joint's range."""
        a = params.arm
        return np.array([(a.theta1_min + a.theta1_max) / 2, (a.theta2_min + a.theta2_max) / 2])


class StepPlant(_ClockedPlant):
    """The engine stepping in (scaled) real time under MSP_SET_MOTOR and SSC-32 commands.

    Parameters
    ----------
    scenario : Scenario
        A mission scenario (the arm plant); its duration bounds the run.
    time_scale : float
        Plant seconds per wall second.
    servo : ServoModel, optional
    preflight : float
        Plant time starts at ``-preflight`` [s]; the engine steps from ``t = 0``.
    clock : callable
        Wall clock [s] (default :func:`time.monotonic`).

    Call :meth:`start` to begin stepping (plant time starts at ``-preflight`` then), :meth:`close`
    to stop; :meth:`result` is the engine's :class:`~quadmanip.sim.SimResult`.
    """

    def __init__(self, scenario, *, time_scale: float = 1.0, servo: ServoModel | None = None,
                 preflight: float = 0.0, clock: Callable[[], float] = time.monotonic) -> None:
        from ..allocation import rotor_wrench
        from ..sim.engine import Engine
        from ..sim.envelope import lost_radius

        if scenario.is_rig:
            raise InputError(f"scenario {scenario.name!r}: a rig has no arm or ESC link; "
                             "the step plant flies missions")
        if not (0.0 <= preflight < 3600.0):
            raise InputError(f"preflight = {preflight}: must be in [0, 3600) s")
        # plant time starts at -preflight: the vehicle rests at its initial state (the
        # engine does not step before t = 0) while the flight software's estimator aligns,
        # as the simulator's own preflight does (Scenario.sensors.preflight)
        super().__init__(time_scale, clock, -float(preflight))
        self._started = False
        # the plant is the truth the devices measure (their own sensor models): its engine
        # runs no sensors or estimator of its own (before, it ran the scenario's, unused:
        # its estimate was nobody's, yet summary.json reported its errors), and keeps the
        # envelope of a flight on estimates
        self.engine = Engine(scenario.model_copy(update={
            "estimator": "none",
            "sim": scenario.sim.model_copy(update={"lost_radius": lost_radius(
                scenario.sim.lost_radius, scenario.estimator)})}), external=True)
        self.params = self.engine.params
        self._rotor_wrench = rotor_wrench
        self._rotor_model = scenario.sim.rotor_model
        self.servo_model = servo or ServoModel()
        self._kp, self._kd, self._tau_max = self.servo_model.gains(self.params)
        self._offset = ServoModel.zero_offsets(self.params)
        self.Tc = self.engine.Tc
        x = self.engine.x
        self._theta_hold = x[[ITH1, ITH2]].copy()
        self._wrench = np.zeros(4)
        self._wrench[UT] = float(self.engine.mem[LM_U + UT])
        self._snap = (0.0, x[:NQ].copy(), x[NQ:NQ + NV].copy(), np.zeros(NV))
        self._cmd = np.zeros(NU)
        self.late_steps = 0  #: samples started more than one period late
        self.steps = 0  #: samples run
        self.error: BaseException | None = None  #: what stopped the stepping thread
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="quadmanip-plant", daemon=True)
        # sample 0 runs now, under the initial command: it loads the compiled loop (seconds
        # on first use in a worktree) before real time starts, not in the first period
        self._step_once()

    # ------------------------------------------------------------------ commands
    def command_motors(self, t: float, pwm_us: np.ndarray) -> None:
        super().command_motors(t, pwm_us)
        pwm = np.clip(np.asarray(pwm_us, dtype=np.float64)[:4], 1000.0, 2000.0)
        _, wrench = self._rotor_wrench(self.params, pwm, self._rotor_model)
        with self._lock:
            self._wrench = wrench

    def joint_setpoints(self, t: float) -> np.ndarray:
        """Joint set-points [rad] (2,) the servos are driven to at plant time ``t``."""
        bank = self.servos
        if bank is None:
            return self._theta_hold.copy()
        pw = bank.pulse_us(t)[list(self.servo_model.channels)]
        sp = pulse_to_angle(pw) + self._offset
        return np.where(np.isfinite(sp), sp, self._theta_hold)

    def servo_torque(self, theta_d: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray
                     ) -> np.ndarray:
        """The servo model's joint torques [N m] (2,)."""
        tau = self._kp * (theta_d - theta) - self._kd * theta_dot
        return np.clip(tau, -self._tau_max, self._tau_max)

    # ------------------------------------------------------------------ state
    def truth(self) -> PlantTruth:
        t = self.now()
        with self._lock:
            _, q, v, vd = self._snap
            return PlantTruth(t, q.copy(), v.copy(), vd.copy())

    @property
    def status(self) -> int:
        """The engine's status (:data:`quadmanip.signals.STATUS_OK` while flying)."""
        return self.engine.status

    @property
    def done(self) -> bool:
        """The scenario's end is reached, the engine stopped, or stepping failed."""
        return self.engine.done or self.error is not None or self._stop.is_set()

    def result(self):
        """The engine's :class:`~quadmanip.sim.SimResult` of the samples run so far."""
        return self.engine.result()

    # ------------------------------------------------------------------ stepping
    def now(self) -> float:
        """Plant time; held at ``-preflight`` until :meth:`start`.

        Before, plant time ran from construction and jumped back at :meth:`start`: the
        GPS device, ticking from the rig's start, scheduled its next fix seconds into
        the jumped-back future (``hil`` with the flight process: the child loads for
        2-5 s, so no fix came in a 4 s flight), and its delay line saw time reverse."""
        if not self._started:
            return self._t_start
        return super().now()

    def start(self) -> StepPlant:
        """Start plant time at ``-preflight`` and begin stepping."""
        self._t0 = self._clock()
        self._started = True
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    def __enter__(self) -> StepPlant:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def _step_once(self) -> None:
        eng, cmd = self.engine, self._cmd
        x = eng.x
        theta, theta_dot = x[[ITH1, ITH2]], x[NQ + ITH1:NQ + ITH2 + 1]
        with self._lock:
            cmd[:4] = self._wrench
        cmd[UJ1:UJ2 + 1] = self.servo_torque(self.joint_setpoints(eng.t), theta, theta_dot)
        v_prev = x[NQ:NQ + NV].copy()
        eng.step(cmd)
        self.steps += 1
        if eng.status == STATUS_OK:
            v = x[NQ:NQ + NV].copy()
            with self._lock:
                self._snap = (eng.t, x[:NQ].copy(), v, (v - v_prev) / self.Tc)

    def _run(self) -> None:
        from ..flight.realtime import request_short_slice

        # each sample is a short burst due at its period
        request_short_slice()
        eng, Tc = self.engine, self.Tc
        try:
            while not self._stop.is_set() and not eng.done:
                wait = ((eng.k + 1) * Tc - self.now()) / self._scale
                if wait > 0:
                    self._stop.wait(min(wait, 0.05))
                    continue
                if -wait * self._scale > Tc:
                    self.late_steps += 1
                self._step_once()
        except Exception as exc:  # noqa: BLE001 - kept for the owner to report
            self.error = exc
