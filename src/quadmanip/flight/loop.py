"""The flight loop at the control period: MSP sensors -> estimate -> control -> SSC-32 + ESCs.

One cycle, at ``k Tc`` of (scaled) wall time:

1. request MSP_RAW_IMU (and MSP_ALTITUDE when the barometer is due) and wait for the
   replies (at most ``sensor_timeout``); GPS bytes waiting on the GPS port are decoded
   (pynmeagps through :class:`~quadmanip.links.nmea.NmeaDecoder`);
2. estimate with :func:`quadmanip.estimation.navigation.nav_step`, the step the
   simulator's sensing stage runs (one implementation), its gains the scenario's;
3. control with the scenario's compiled controller kernel (fbl/dflc/fmrlc) on the
   reference of the mission plan (the simulator's ``plan`` reference kernel);
4. allocate the wrench to ESC pulses (the allocation kernel) and send MSP_SET_MOTOR;
   send the joints' reference angles to the SSC-32 as pulse widths (the servos are
   position loops: the controller's joint torques are not sent; the joint angles the
   controller sees are the commanded ones -- the SSC-32 has no angle feedback);
5. telemetry every ``telemetry_every`` cycles: a state frame and an IMU frame.

A cycle that ends after its period is late (counted); a late cycle's missed periods
are skipped, and the loop's clock (the estimator's ``dt``, the mission time) is the
period's, so the mission keeps pace with the plant.

Failsafes (:class:`FlightFailsafe`, exit code 4 in the CLI, the cause logged):

- the board's port lost, or no MSP_RAW_IMU reply for ``sensor_timeout``: nothing to
  fly on; motors idle are sent if the port still takes them, and the vehicle falls
  to the pad (the plant's ground);
- another link lost (SSC-32, GPS, telemetry): :class:`Landing` flies the vehicle
  down onto the pad on the IMU and what is left of the estimate, then motors idle.

GPS fixes: :class:`~quadmanip.links.nmea.FixAssembler` makes one fix of each epoch's
GGA, RMC and VTG (whichever arrived), and drops an epoch whose RMC contradicts its GGA;
an outage (no fix) is not a failsafe: the estimator coasts.
"""

from __future__ import annotations

import math
import os
import select
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..state import Q_NAMES, V_NAMES

__all__ = ["FlightFailsafe", "FlightPorts", "FlightReport", "FlightSoftware", "Landing",
           "SensorGate"]


class FlightFailsafe(Exception):
    """The loop stopped for safety: ``cause`` says why (exit code 4 in the CLI)."""

    def __init__(self, cause: str, t: float) -> None:
        super().__init__(f"failsafe at t = {t:.3f} s: {cause}")
        self.cause = cause
        self.t = t


@dataclass(frozen=True)
class FlightPorts:
    """Serial ports of the board (MSP), the SSC-32, the GPS, and optionally telemetry."""

    fc: str
    servo: str
    gps: str
    telemetry: str | None = None
    baud: int = 1_000_000
    gps_baud: int = 9600


#: The sensor reads of a cycle end this fraction of the period after its start: the
#: rest is the compute budget.  0.7 left 0.54 ms of the 1.8 ms period, under the
#: compute's p99 in real-time HIL flights on the 2-core machine (0.39-0.68 ms, p99.9
#: 0.6-1.7 ms; 8 clean flights, docs/hardware.md), so a reply later than 1.26 ms made
#: the cycle late; 0.6 leaves 0.72 ms (>= every flight's p99) and a reply later than
#: 1.08 ms is held over to the next cycle instead.
READ_DEADLINE = 0.6


@dataclass
class FlightReport:
    """What a flight did: cycles, late cycles, failsafe cause (None: completed)."""

    cycles: int = 0
    late: int = 0
    failsafe: str | None = None
    t_end: float = 0.0
    imu_timeouts: int = 0
    gps_fixes: int = 0
    telemetry_frames: int = 0
    not_ready: int = 0  #: mission cycles without a finite estimate (nothing commanded)
    stopped: bool = False  #: ended early by ``run(stop=...)``
    #: the flight side's decoders, by port kind (``fc``: MSP replies, ``gps``: NMEA and
    #: the fixes assembled): DecoderStats counts
    decoders: dict[str, dict[str, int]] = field(default_factory=dict)
    x_hat: list[np.ndarray] = field(default_factory=list, repr=False)
    #: per cycle, wall seconds: (sensor reads incl. waiting for the replies, the rest of
    #: the cycle, start after the period's due time)
    timing: list[tuple[float, float, float]] = field(default_factory=list, repr=False)
    #: per GPS fix handed to the estimator: (t, X, Y, Xd, Yd, applied), the fix in {I}
    #: [m, m/s] (NaN: not in the fix) and the bit mask of the updates the horizontal
    #: filter applied (``estimation.horizontal.FIX_*``: 1 X, 2 Y, 4 Xd, 8 Yd; the rest
    #: refused by the innovation gate)
    gps_log: list[tuple[float, ...]] = field(default_factory=list, repr=False)

    #: the columns of :attr:`x_hat` (a cycle's time, then the estimate: q, then v)
    X_HAT_COLUMNS: ClassVar[tuple[str, ...]] = ("t",) + tuple(
        f"{n}_est" for n in Q_NAMES + V_NAMES)
    #: the columns of :attr:`gps_log`
    GPS_LOG_COLUMNS: ClassVar[tuple[str, ...]] = ("t", "X", "Y", "Xd", "Yd", "applied")

    def x_hat_array(self) -> np.ndarray:
        """:attr:`x_hat` as one array (cycles, :attr:`X_HAT_COLUMNS`)."""
        return np.array(self.x_hat, dtype=np.float64).reshape(-1, len(self.X_HAT_COLUMNS))

    @property
    def late_fraction(self) -> float:
        return self.late / self.cycles if self.cycles else 0.0

    #: the scalar fields :meth:`save` writes as JSON (the arrays go beside them)
    _SCALARS: ClassVar[tuple[str, ...]] = (
        "cycles", "late", "failsafe", "t_end", "imu_timeouts", "gps_fixes",
        "telemetry_frames", "not_ready", "stopped", "decoders")

    def save(self, path) -> None:
        """Write the report to ``path`` (``.npz``: the scalars as JSON, :attr:`x_hat` and
        :attr:`timing` as arrays) atomically: a flight process hands it to ``hil`` so."""
        import json

        from ..atomic import atomic_file

        meta = json.dumps({k: getattr(self, k) for k in self._SCALARS})
        xh = self.x_hat_array()
        tm = np.array(self.timing, dtype=np.float64).reshape(-1, 3)
        gl = np.array(self.gps_log, dtype=np.float64).reshape(-1, len(self.GPS_LOG_COLUMNS))
        with atomic_file(path, "wb", what="--report") as fh:
            np.savez(fh, meta=np.array(meta), x_hat=xh, timing=tm, gps_log=gl)

    @classmethod
    def load(cls, path) -> FlightReport:
        """The report :meth:`save` wrote."""
        import json

        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            xh, tm, gl = z["x_hat"], z["timing"], z["gps_log"]
        rep = cls(**meta)
        rep.x_hat = list(xh)
        rep.timing = [tuple(r) for r in tm.tolist()]
        rep.gps_log = [tuple(r) for r in gl.tolist()]
        return rep

    def estimation_errors(self, truth: dict[str, np.ndarray]) -> dict:
        """summary.json's ``estimation`` block for this flight: :attr:`x_hat` taken at the
        times of ``truth`` (a plant's :meth:`~quadmanip.sim.SimResult.columns`; linear
        interpolation between the flight's cycles, samples outside them left out) against
        it (:func:`quadmanip.sim.summary.estimation_errors`)."""
        from ..sim.columns import EST_NAMES
        from ..sim.summary import estimation_errors

        t = np.asarray(truth["t"], dtype=float)
        xh = self.x_hat_array()
        if xh.shape[0] < 2:  # nothing to interpolate: no samples
            xh = np.full((2, xh.shape[1]), np.nan)
        keep = (t >= xh[0, 0]) & (t <= xh[-1, 0])
        cols = {k: np.asarray(v)[keep] for k, v in truth.items()}
        for name in EST_NAMES:  # the summary's estimate columns, a subset of x_hat's
            cols[name] = np.interp(cols["t"], xh[:, 0], xh[:, self.X_HAT_COLUMNS.index(name)])
        return estimation_errors(cols)

    def timing_summary(self) -> dict[str, dict[str, float]]:
        """Median, 95th percentile and worst [ms] of each :attr:`timing` column."""
        a = np.array(self.timing, dtype=np.float64).reshape(-1, 3) * 1e3
        out = {}
        for j, name in enumerate(("read_ms", "compute_ms", "start_delay_ms")):
            col = a[:, j]
            out[name] = ({"median": float(np.median(col)), "p95": float(np.percentile(col, 95)),
                          "max": float(col.max())} if col.size else {})
        return out


class SensorGate:
    """Plausibility of the board's readings: what the MSP checksum lets through.

    MSP v1's XOR checksum misses two flipped bits in the same position of two bytes
    (about 0.3 % of 24-byte replies at 1 % byte errors: ~2 a second at 555 Hz), and
    a flipped high bit makes a reading of tens of g.  A reading is rejected (the last
    one held, as for a lost reply) when it lies outside its sensor's full-scale range,
    or jumps from the last accepted one by more than a body can between two readings
    (``gyro_step`` rad/s, ``accel_step`` m/s^2, ``alt_step`` m).  A rejected reading
    that agrees (within the same steps) with the reading rejected just before it is
    accepted: two independently corrupted readings do not agree, so either the vehicle
    really moved while readings were lost, or the reference itself was a corrupted
    reading that got through (below); after ``relock`` consecutive jump rejections the
    reading is accepted whatever it is.

    ``gyro_step`` = 1 rad/s per reading: the thesis vehicle's largest roll torque,
    ~1.5 N m on I_x = 0.0132 kg m^2, changes the rate by 0.2 rad/s in a 1.8 ms period
    (5x margin).  It was 5 rad/s, and a flip of the gyro's bit 10 (1024 counts of
    4/14.375 deg/s = 4.97 rad/s) got through as the reference; the true readings after
    it were then rejected as jumps and the corrupted one held for the ``relock``
    cycles: a HIL flight at 1 % byte errors took 5 deg of roll error in 12 ms from
    one such reading and was lost.  Offline, 200,000 replies of a smooth rotation at
    1 % byte errors (``tests/links/test_sensor_gate.py`` flies 30,000): gyro error of
    the held readings integrated over the run 0.171 rad with the old gate, 0.024 rad
    with this one (30,000: 0.015 and 0.001).
    Measured before any gate: pitch estimate 7 deg off after the preflight, X 8 m.
    """

    def __init__(self, suite, gyro_step: float = 1.0, accel_step: float = 15.0,
                 alt_step: float = 5.0, relock: int = 3) -> None:
        self.gyro_max = 1.01 * suite.gyro.full_scale
        self.accel_max = 1.01 * suite.accel.full_scale
        self.mag_max = 1.01 * suite.mag.full_scale
        self.gyro_step, self.accel_step, self.alt_step = gyro_step, accel_step, alt_step
        self.relock = relock
        self._imu = None
        self._imu_rejected = None  #: the last reading rejected for a jump (None: accepted)
        self._alt = math.nan
        self._alt_rejected = math.nan
        self._n_imu = self._n_alt = 0
        self.rejected = 0  #: readings rejected

    def _imu_close(self, r, ref) -> bool:
        return bool(np.all(np.abs(r.gyro_b - ref.gyro_b) <= self.gyro_step)
                    and np.all(np.abs(r.accel_b - ref.accel_b) <= self.accel_step))

    def imu(self, r) -> bool:
        """True if the RawImu ``r`` is plausible (then it becomes the reference)."""
        g, a, m = r.gyro_b, r.accel_b, r.mag_b
        ok = bool(np.all(np.abs(g) <= self.gyro_max) and np.all(np.abs(a) <= self.accel_max)
                  and not np.any(np.abs(m) > self.mag_max))
        if ok and self._imu is not None and self._n_imu < self.relock:
            ok = self._imu_close(r, self._imu) or (
                self._imu_rejected is not None and self._imu_close(r, self._imu_rejected))
            self._n_imu = 0 if ok else self._n_imu + 1
            self._imu_rejected = None if ok else r
        if ok:
            self._imu, self._n_imu, self._imu_rejected = r, 0, None
        else:
            self.rejected += 1
        return ok

    def altitude(self, z: float) -> bool:
        """True if the barometer's altitude ``z`` [m] is plausible."""
        ok = math.isfinite(z)
        if ok and math.isfinite(self._alt) and self._n_alt < self.relock:
            ok = (abs(z - self._alt) <= self.alt_step
                  or abs(z - self._alt_rejected) <= self.alt_step)
            self._n_alt = 0 if ok else self._n_alt + 1
            self._alt_rejected = math.nan if ok else z
        if ok:
            self._alt, self._n_alt, self._alt_rejected = z, 0, math.nan
        else:
            self.rejected += 1
        return ok


class Landing:
    """The land failsafe: hold the horizontal position and heading, descend, detect the pad.

    Begun when a link other than the board's is lost (servo, GPS, telemetry): the
    IMU still arrives, so the vehicle can be flown down rather than dropped.  The
    reference freezes the mission's at the failsafe (arm, heading) with X, Y the
    estimate then, and ``Z`` descending at ``speed``; touchdown is the pad stopping
    the descent: the estimate ``touch_gap`` above the descending reference with a
    vertical speed under ``still_speed`` for ``still_time`` (no pad height is known
    to the flight software).  Then motors idle.
    """

    def __init__(self, speed: float = 0.5, touch_gap: float = 0.3, still_speed: float = 0.15,
                 still_time: float = 0.5) -> None:
        if not (0.0 < speed <= 5.0):
            raise InputError(f"land speed = {speed}: must be in (0, 5] m/s")
        self.speed, self.touch_gap = float(speed), float(touch_gap)
        self.still_speed, self.still_time = float(still_speed), float(still_time)
        self.cause: str | None = None
        self._t0 = 0.0
        self._ref0: np.ndarray | None = None
        self._still = 0.0

    @property
    def active(self) -> bool:
        return self.cause is not None

    def begin(self, cause: str, t: float, x_hat: np.ndarray, ref: np.ndarray) -> None:
        """Start landing at ``t`` (a second cause while landing is ignored)."""
        from ..signals import NRV, REF_ACC, REF_POS, REF_VEL, RV_X, RV_Y, RV_Z
        from ..state import IX, IY, IZ

        if self.active:
            return
        self.cause, self._t0 = cause, float(t)
        r = ref.copy()
        r[REF_VEL:REF_VEL + NRV] = 0.0
        r[REF_ACC:REF_ACC + NRV] = 0.0
        for rv, ix in ((RV_X, IX), (RV_Y, IY), (RV_Z, IZ)):
            if math.isfinite(x_hat[ix]):
                r[REF_POS + rv] = x_hat[ix]
        self._ref0 = r

    def reference(self, t: float, ref: np.ndarray) -> None:
        """The landing reference at ``t`` into ``ref``."""
        from ..signals import REF_POS, REF_VEL, RV_Z

        assert self._ref0 is not None
        ref[:] = self._ref0
        ref[REF_POS + RV_Z] -= self.speed * (t - self._t0)
        ref[REF_VEL + RV_Z] = -self.speed

    def touched_down(self, t: float, x_hat: np.ndarray, dt: float) -> bool:
        """True once the pad has held the vehicle ``still_time`` (call every cycle)."""
        from ..signals import REF_POS, RV_Z
        from ..state import IZ, XV

        assert self._ref0 is not None
        z_ref = self._ref0[REF_POS + RV_Z] - self.speed * (t - self._t0)
        if x_hat[IZ] - z_ref > self.touch_gap and abs(x_hat[XV + IZ]) < self.still_speed:
            self._still += dt
        else:
            self._still = 0.0
        return self._still >= self.still_time


def _read_now(fd: int) -> bytes:
    """What the port ``fd`` has now (b"" if nothing): :func:`_read_ready` if ``select``
    says it is readable.  (A raw tty, VMIN = VTIME = 0, reads 0 bytes both when it has
    nothing and when its other side is gone: only after select said readable does 0
    bytes mean gone.)"""
    if not select.select([fd], [], [], 0.0)[0]:
        return b""
    return _read_ready(fd)


def _read_ready(fd: int) -> bytes:
    """Read the port ``fd`` that select said is readable; a port gone (0 bytes, or EIO
    from a pty whose other side closed) raises OSError."""
    try:
        data = os.read(fd, 4096)
    except BlockingIOError:
        return b""
    if not data:
        raise OSError("port closed (readable, 0 bytes)")
    return data


def _write_all(fd: int, data: bytes, timeout: float) -> None:
    """Write ``data`` to the non-blocking port ``fd``, waiting at most ``timeout`` [s] for
    room (a full buffer: nobody reading); what does not fit then is dropped, as a UART
    would overrun."""
    view = memoryview(data)
    end = time.monotonic() + timeout
    while view:
        try:
            view = view[os.write(fd, view):]
        except BlockingIOError:
            left = end - time.monotonic()
            if left <= 0 or not select.select([], [fd], [], left)[1]:
                return


class FlightSoftware:
    """The flight loop of ``scenario`` (its controller, gains, plan, estimator gains).

    Parameters
    ----------
    scenario : Scenario
        A mission scenario.
    ports : FlightPorts
    time_scale : float
        Plant seconds per wall second (the devices' ``--time-scale``).
    sensor_timeout : float
        Seconds of consecutive control periods without an IMU reply (each period asked
        and waited) before the failsafe.
    telemetry_every : int
        Cycles between telemetry frames.
    land_speed : float
        Descent rate of the land failsafe [m/s] (:class:`Landing`).
    """

    def __init__(self, scenario, ports: FlightPorts, *, time_scale: float = 1.0,
                 sensor_timeout: float = 0.2, telemetry_every: int = 10,
                 land_speed: float = 0.5) -> None:
        from ..allocation import ROTOR_MODELS, OmegaMixer
        from ..control import make_controller
        from ..sim.engine import prepare
        from ..sim.references import REFERENCE_KINDS, reference_id

        if scenario.is_rig:
            raise InputError(f"scenario {scenario.name!r}: a rig has no flight software here")
        if not (time_scale > 0 and math.isfinite(time_scale)):
            raise InputError(f"time_scale = {time_scale}: must be a finite number > 0")
        self.scenario = scenario
        self.ports = ports
        self.scale = float(time_scale)
        self.sensor_timeout = float(sensor_timeout)
        self.telemetry_every = int(telemetry_every)
        Landing(land_speed)  # validated before any work
        self.land_speed = float(land_speed)
        prep = prepare(scenario)
        self.params = prep.params
        self.Tc = scenario.sim.control_period
        self.ctrl = make_controller(scenario.controller, self.params, self.Tc,
                                    scenario.controller_gains())
        self.ctrl.reset()
        self._ref_fn = REFERENCE_KINDS[reference_id("plan")].kernel
        self._ref_bundle = (prep.plan.breaks, prep.plan.coeffs)
        mixer = OmegaMixer(self.params)
        self._alloc = (ROTOR_MODELS[scenario.sim.rotor_model], mixer._Einv,
                       mixer._G_pwm_inv, mixer._A_pwm)
        from ..params.layout import params_array
        self._p = params_array(self.params)
        self.suite = scenario.sensors.suite()
        self._ng = scenario.nav_gains().to_array()
        self.x0 = prep.x0
        self._warm_up()

    def _warm_up(self) -> None:
        """Load the compiled kernels (seconds on first use in a worktree) on scratch
        arrays, before any real time starts, so the first cycles are not late."""
        from ..allocation._kernels import allocate
        from ..estimation.navigation import nav_step, new_nav_state
        from ..signals import C_SIZE, M_SIZE, REF_SIZE
        from ..state import NX

        meas, ref, cmd = np.zeros(M_SIZE), np.zeros(REF_SIZE), np.zeros(C_SIZE)
        self._ref_fn(self._ref_bundle, 0.0, self.Tc, ref)
        c = self.ctrl
        c.kernel(c.cparams.copy(), c.cstate.copy(), c.p_nom, 0.0, meas, ref, cmd)
        nav_step(new_nav_state(), self._ng, 0.0, np.zeros(3), np.array([0.0, 0.0, 9.81]),
                 np.array([1e-5, 2e-5, -3e-5]), True, 0.0, True, math.nan, False,
                 np.full(5, np.nan), False, np.zeros(NX))
        allocate(self._p, *self._alloc, np.array([10.0, 0, 0, 0]), np.zeros(4), np.zeros(4))

    def run(self, duration: float, preflight: float = 0.0,
            stop: Callable[[], bool] | None = None, start: float | None = None
            ) -> FlightReport:
        """Fly ``duration`` plant seconds after ``preflight`` seconds of estimating only
        (motors and servos not commanded; the mission clock starts at 0 after it); raises
        :class:`FlightFailsafe` on a failsafe (the report so far is its ``report``).
        ``stop()``, checked every cycle, ends the flight early (``hil``: the plant is done,
        e.g. diverged; :attr:`FlightReport.stopped` is then True).  ``start`` is the
        :func:`time.monotonic` instant of the first period (default: now); the clock is
        the system's, so a flight process can share a plant's start."""
        import serial

        from ..allocation._kernels import allocate
        from ..estimation.horizontal import H_FIX_APPLIED
        from ..estimation.navigation import N_HOR, nav_step, new_nav_state
        from ..links.msp import (
            MSP_ALTITUDE,
            MSP_RAW_IMU,
            Altitude,
            MspDecoder,
            MultiWiiUnits,
            RawImu,
            SetMotor,
        )
        from ..links.nmea import FixAssembler, GeoOrigin, NmeaDecoder
        from ..links.ssc32 import GroupMove, ServoTarget, angle_to_pulse
        from ..links.step import ServoModel
        from ..links.telemetry import (
            FLAG_LANDING,
            T_IMU,
            T_STATE,
            ImuSample,
            StateSample,
            encode_frame,
        )
        from ..signals import C_SIZE, C_U, M_SIZE, M_V, REF_POS, REF_SIZE, RV_TH1, RV_TH2
        from ..state import ITH1, ITH2, NX, UT, UTAU3
        from .realtime import request_short_slice

        rep = FlightReport()
        Tc, scale = self.Tc, self.scale
        request_short_slice()  # the loop's thread: woken each period, runs ~0.2 ms
        units, origin = MultiWiiUnits(), GeoOrigin()
        offset = ServoModel.zero_offsets(self.params)
        ns = new_nav_state()
        x_hat = np.zeros(NX)
        meas, ref, cmd = np.zeros(M_SIZE), np.zeros(REF_SIZE), np.zeros(C_SIZE)
        pwm, produced = np.zeros(4), np.zeros(4)
        gps = np.full(5, np.nan)
        baro_dt, mag_dt = 1.0 / self.suite.baro.rate_hz, 1.0 / self.suite.mag.rate_hz
        next_baro = next_mag = -preflight
        t_prev = math.nan
        opened = []
        t = 0.0

        def fail(cause: str) -> FlightFailsafe:
            rep.failsafe, rep.t_end = cause, t
            e = FlightFailsafe(cause, t)
            e.report = rep  # type: ignore[attr-defined]
            return e

        try:
            fc = serial.Serial(self.ports.fc, self.ports.baud, timeout=0)
            opened.append(fc)
            sv = serial.Serial(self.ports.servo, self.ports.baud, timeout=0)
            opened.append(sv)
            gp = serial.Serial(self.ports.gps, self.ports.gps_baud, timeout=0)
            opened.append(gp)
            tm = (serial.Serial(self.ports.telemetry, 115200, timeout=0)
                  if self.ports.telemetry else None)
            if tm is not None:
                opened.append(tm)
        except (OSError, serial.SerialException) as exc:
            for p in opened:
                p.close()
            raise InputError(f"port: cannot open ({exc})") from None
        msp_dec, nmea_dec = MspDecoder(directions=">!", known_only=True), NmeaDecoder()
        assembler = FixAssembler(origin)
        land = Landing(self.land_speed)
        gate = SensorGate(self.suite)
        imu_req = RawImu.request().encode()
        alt_req = Altitude.request().encode()
        # the ports are read and written on their descriptors (pyserial opens them
        # non-blocking): one select and one read per wake-up, one write per message.
        # Through pyserial's read/in_waiting a cycle made ~5 selects and ~5 ioctls
        # (profiled: 0.5 ms of CPU a cycle with the profiler on); reads block in select
        # until the reply or the deadline: no busy poll
        period = Tc / scale
        fc_fd = fc.fileno()
        gp_fd: int | None = gp.fileno()
        sv_fd: int | None = sv.fileno()
        wall0 = time.monotonic() if start is None else float(start)
        held = {"imu": RawImu(np.array([0.0, 0.0, 9.81]), np.zeros(3), np.full(3, np.nan)),
                "wall": wall0, "baro": math.nan}  # the last plausible readings
        cyc: dict = {"imu": None, "alt": False}  # this cycle's fresh readings
        misses = 0  # consecutive periods without a fresh IMU reading

        def take(data: bytes, fresh: bool) -> None:
            """Decode the board's replies; plausible ones become the held readings, and
            this cycle's when ``fresh``."""
            for f in msp_dec.feed(data):
                if f.direction != ">":
                    continue
                if f.cmd == MSP_RAW_IMU:
                    r = RawImu.from_payload(f.payload, units)
                    if gate.imu(r):
                        held["imu"], held["wall"] = r, time.monotonic()
                        if fresh:
                            cyc["imu"] = r
                elif f.cmd == MSP_ALTITUDE:
                    z = Altitude.from_payload(f.payload, units).altitude
                    if gate.altitude(z):
                        held["baro"] = z
                        if fresh:
                            cyc["alt"] = True

        n_pre = int(round(preflight / Tc))
        n_end = int(math.floor(duration / Tc + 1e-9)) + n_pre
        # the cycle runs in period ``slot`` of wall time and takes its time from it: a late
        # cycle's missed periods are skipped and the clock (estimator dt, mission time)
        # follows the wall, so the mission does not fall behind the plant
        slot = 0
        k = 0
        try:
            while slot < n_end:
                if stop is not None and stop():
                    rep.stopped = True
                    break
                t = (slot - n_pre) * Tc
                due = wall0 + slot * period
                now = time.monotonic()
                if due > now:
                    time.sleep(due - now)
                start = time.monotonic()
                try:
                    want_baro = t >= next_baro
                    # replies that came after the last cycle's deadline are a period old:
                    # taken as the held readings, so they do not pass for this cycle's
                    take(_read_now(fc_fd), False)
                    _write_all(fc_fd, imu_req + (alt_req if want_baro else b""), period)
                    cyc["imu"], cyc["alt"] = None, not want_baro
                    # a reply lost to a line error (or late) is waited for until
                    # READ_DEADLINE of the period, then the cycle holds the last reading
                    # (a reply that comes later is taken at the next cycle's start):
                    # waiting two periods made every lost reply a late cycle (29 % late
                    # at 1 % byte errors); only sensor_timeout without any is fatal
                    deadline = start + READ_DEADLINE * period
                    while cyc["imu"] is None or not cyc["alt"]:
                        left = deadline - time.monotonic()
                        if left <= 0:
                            break  # a lost barometer reply is not fatal
                        if select.select([fc_fd], [], [], left)[0]:
                            take(_read_ready(fc_fd), True)
                    imu = cyc["imu"]
                    got_alt = cyc["alt"] and want_baro
                    if imu is None:
                        # counted in the loop's own periods, each of which asked and waited:
                        # in wall time a process starved of CPU for a moment (load 12 on
                        # the 2 cores) read as a dead board
                        rep.imu_timeouts += 1
                        misses += 1
                        if misses * Tc > self.sensor_timeout:
                            raise fail(f"sensor timeout: no MSP_RAW_IMU reply in "
                                       f"{misses} periods ({misses * Tc:.3f} s)")
                        imu = held["imu"]
                    else:
                        misses = 0
                    baro = held["baro"]
                except (OSError, serial.SerialException) as exc:
                    raise fail(f"port lost: board (MSP): {type(exc).__name__}: {exc}") from None
                new_gps = False
                fixes = []
                if gp_fd is not None:
                    try:
                        data = _read_now(gp_fd)
                        if data:
                            fixes = [assembler.feed(m, t) for m in nmea_dec.feed(data)]
                    except (OSError, serial.SerialException) as exc:
                        gp_fd = None
                        land.begin(f"port lost: GPS: {type(exc).__name__}: {exc}", t, x_hat,
                                   ref)
                fixes.append(assembler.poll(t))
                for fix in fixes:
                    if fix is not None:  # at most one a cycle at 1-10 Hz: the last wins
                        gps[:] = fix
                        new_gps = True
                        rep.gps_fixes += 1
                read_end = time.monotonic()
                new_mag = t >= next_mag
                if new_mag:
                    next_mag += mag_dt
                new_baro = want_baro and got_alt
                if want_baro:
                    next_baro += baro_dt
                dt = 0.0 if math.isnan(t_prev) else t - t_prev
                t_prev = t
                nav_step(ns, self._ng, dt, imu.gyro_b, imu.accel_b, imu.mag_b, new_mag,
                         baro, new_baro, math.nan, False, gps, new_gps, x_hat)
                if new_gps:
                    rep.gps_log.append((t, gps[0], gps[1], gps[3], gps[4],
                                        ns[N_HOR + H_FIX_APPLIED]))
                flying = t >= 0.0 and bool(np.all(np.isfinite(x_hat[:NX])))
                if t >= 0.0 and not flying:
                    rep.not_ready += 1  # the estimator not yet aligned: estimate only
                if flying:
                    if land.active:
                        land.reference(t, ref)
                        if land.touched_down(t, x_hat, Tc):
                            raise fail(f"{land.cause}; landed at t = {t:.2f} s")
                    else:
                        self._ref_fn(self._ref_bundle, t, Tc, ref)
                    th_d = np.array([ref[REF_POS + RV_TH1], ref[REF_POS + RV_TH2]])
                    meas[:NX] = x_hat
                    meas[ITH1], meas[ITH2] = th_d  # commanded joint angles (no feedback)
                    meas[M_V + ITH1] = meas[M_V + ITH2] = 0.0
                    self.ctrl.kernel(self.ctrl.cparams, self.ctrl.cstate, self.ctrl.p_nom, t,
                                     meas, ref, cmd)
                    if not np.all(np.isfinite(cmd)):
                        raise fail("controller output is not finite")
                    allocate(self._p, *self._alloc, cmd[C_U + UT:C_U + UTAU3 + 1].copy(), pwm,
                             produced)
                    pw = np.clip(np.round(angle_to_pulse(th_d - offset)), 500, 2500).astype(int)
                    try:
                        _write_all(fc_fd, SetMotor(tuple(int(round(p)) for p in pwm)
                                                   + (1000,) * 4).frame().encode(), period)
                    except (OSError, serial.SerialException) as exc:
                        raise fail(f"port lost: board (MSP): {type(exc).__name__}: "
                                   f"{exc}") from None
                    if sv_fd is not None:
                        try:
                            _write_all(sv_fd, GroupMove((ServoTarget(0, int(pw[0])),
                                                         ServoTarget(1, int(pw[1])))).encode(),
                                       period)
                        except (OSError, serial.SerialException) as exc:
                            sv_fd = None  # the SSC-32 holds its last pulses
                            land.begin(f"port lost: servo (SSC-32): {type(exc).__name__}: "
                                       f"{exc}", t, x_hat, ref)
                    if tm is not None and k % self.telemetry_every == 0:
                        smp = StateSample(t, x_hat[:8].copy(), x_hat[8:].copy(),
                                          tuple(int(round(p)) for p in pwm),
                                          tuple(int(p) for p in pw), rep.late,
                                          FLAG_LANDING if land.active else 0)
                        imu_s = ImuSample(t, imu.gyro_b, imu.accel_b, imu.mag_b)
                        try:
                            n_tm = rep.telemetry_frames
                            tm.write(encode_frame(n_tm & 0xFFFF, T_STATE, smp.to_payload())
                                     + encode_frame((n_tm + 1) & 0xFFFF, T_IMU,
                                                    imu_s.to_payload()))
                            rep.telemetry_frames += 2
                        except (OSError, serial.SerialException) as exc:
                            tm = None
                            land.begin(f"port lost: telemetry: {type(exc).__name__}: {exc}",
                                       t, x_hat, ref)
                    rep.x_hat.append(np.concatenate([[t], x_hat]))
                rep.cycles += 1
                k += 1
                end = time.monotonic()
                rep.timing.append((read_end - start, end - read_end, start - due))
                slot += 1
                if end > due + period:  # overran its period: start the next one now
                    rep.late += 1
                    slot = max(slot, int(math.ceil((end - wall0) / period)))
            rep.t_end = t
            if land.active:
                raise fail(f"{land.cause}; still landing at the end (t = {t:.2f} s)")
            return rep
        finally:
            rep.decoders = {"fc": {**msp_dec.stats.as_dict(), "implausible": gate.rejected},
                            "gps": {**nmea_dec.stats.as_dict(), "fixes": assembler.fixes,
                                    "fixes_without_velocity": assembler.without_velocity,
                                    "fixes_without_position": assembler.without_position,
                                    "fixes_from_rmc": assembler.from_rmc,
                                    "fixes_rejected": assembler.rejected,
                                    "velocity_mismatch": assembler.velocity_mismatch}}
            try:
                fc.write(SetMotor((1000,) * 8).frame().encode())
            except Exception:  # noqa: BLE001 - best effort on a port that may be gone
                pass
            for p in opened:
                try:
                    p.close()
                except Exception:  # noqa: BLE001
                    pass
