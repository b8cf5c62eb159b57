"""Rotor-assembly identification from rig data (Chapter 3) and the parameter file it feeds.

Fits per rotor (u = PWM pulse width [us]):

* ``Omega^2 = a u + b``   Eq. (pwm_wi), Table pwmvsangvel;
* ``F = c u + d``         Eq. (F_j), Table pwmvsthrustmoment (N here; the thesis wrote gf);
* ``M = e u + h``         Eq. (M_j), same table;
* ``F = K_F Omega^2``, ``M = K_M Omega^2``  Eqs. (Fi)-(Mi), Table vales_KF_KM,
  least squares through the origin on the rows where F (or M) and Omega are known.

Drag moment.  The measured reaction torque when the rig has it (and it carries a
signal); otherwise the thesis's route, Eq. (Pi) ``P = Omega M`` with the drawn
electrical power: ``M = eta V I / Omega``.  Raw electrical power (eta = 1, as the
thesis did) overestimates the moment: on the two shared RCbenchmark logs with a
torque cell, ``sum(V I / Omega) / sum(torque)`` is 2.3 and 2.7.  Without a
measured torque the efficiency defaults to 1 and the result carries a warning.

Rows where the rotor does not turn are left out of every fit: speed 0 when the
speed is logged, else thrust below 5 % of the largest thrust (the ESC's dead
band below ~1100 us; thesis-notes: thrust is zero below the fit's crossing).

A fit is kept only when its slope is significantly positive (the lower end of
its confidence interval above 0); otherwise it is reported as not fitted, with
the reason, and never turned into a rotor parameter.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError

from .._validate import validation_message
from ..errors import InputError
from ..params import ParameterError, RotorParams, SystemParams, dump_toml, params_from_dict
from .fits import LinearFit, fit_line, fit_through_origin
from .rig import RigData

__all__ = [
    "FIT_NAMES",
    "RotorIdentification",
    "identify_rotor",
    "identified_params",
    "identified_toml",
]

#: The fits, by key, with the thesis equation they implement.
FIT_NAMES: Mapping[str, str] = {
    "omega_sq": "Omega^2 = a u + b",
    "thrust": "F = c u + d",
    "moment": "M = e u + h",
    "K_F": "F = K_F Omega^2",
    "K_M": "M = K_M Omega^2",
}

#: RotorParams fields provided by each fit.
_PARAM_OF_FIT: Mapping[str, tuple[str, ...]] = {
    "omega_sq": ("a", "b"), "thrust": ("c", "d"), "moment": ("e", "h"),
    "K_F": ("K_F",), "K_M": ("K_M",),
}

MomentSource = Literal["auto", "torque", "power"]


@dataclass(frozen=True)
class RotorIdentification:
    """Result of :func:`identify_rotor`.

    Attributes
    ----------
    source : str
        The rig file.
    fits : mapping of str to LinearFit
        Successful fits by key (:data:`FIT_NAMES`).
    unfitted : mapping of str to str
        Fits that could not be made, with the reason.
    pwm_range_us : (float, float)
        Lowest and highest PWM of the rows used.
    moment_source : str
        ``"torque"``, ``"power"`` (with the efficiency) or ``"none"``.
    motor_efficiency : float or None
        Efficiency used for ``M = eta V I / Omega`` (None when torque was used).
    warnings, notes : tuple of str
        Doubts about the data or fits; what was done.
    """

    source: str
    fits: Mapping[str, LinearFit]
    unfitted: Mapping[str, str]
    pwm_range_us: tuple[float, float]
    moment_source: str
    motor_efficiency: float | None = None
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    power_to_torque_ratio: float | None = field(default=None)

    @property
    def complete(self) -> bool:
        """Whether all five fits exist (a full rotor can be written)."""
        return all(k in self.fits for k in FIT_NAMES)

    def values(self) -> dict[str, float]:
        """Identified RotorParams values (SI) of the fits that exist."""
        out: dict[str, float] = {}
        for key, fit in self.fits.items():
            names = _PARAM_OF_FIT[key]
            out[names[0]] = fit.slope
            if len(names) > 1:
                out[names[1]] = fit.intercept
        return out

    def rotor_params(self, *, pwm_min: float | None = None, pwm_max: float | None = None,
                     fill_from: RotorParams | None = None) -> RotorParams:
        """The identified :class:`~quadmanip.params.RotorParams`.

        Parameters
        ----------
        pwm_min, pwm_max : float, optional
            Command range written to the rotor [us]; default the PWM range of the
            data used (the fits are not valid outside it).
        fill_from : RotorParams, optional
            Take parameters that could not be fitted from this rotor (said in
            the returned rotor's origin; see :func:`identified_params`).

        Raises
        ------
        InputError
            Fits missing (and no ``fill_from``), or values RotorParams refuses.
        """
        vals: dict[str, Any] = self.values()
        missing = [k for k in FIT_NAMES if k not in self.fits]
        if missing and fill_from is None:
            have = "; ".join(f"{FIT_NAMES[k]} (R^2 = {f.r2:.4f})" for k, f in self.fits.items())
            why = "; ".join(f"{FIT_NAMES[k]} ({self.unfitted.get(k, 'not fitted')})"
                            for k in missing)
            raise InputError(
                f"cannot build a rotor from {self.source}: not fitted: {why}. "
                f"Fitted: {have or 'nothing'}. (Option: take the missing values from the base "
                "parameter set, --fill-from-base.)"
            )
        if fill_from is not None:
            for k in missing:
                for name in _PARAM_OF_FIT[k]:
                    vals[name] = float(getattr(fill_from, name))
        vals["pwm_min"] = float(self.pwm_range_us[0] if pwm_min is None else pwm_min)
        vals["pwm_max"] = float(self.pwm_range_us[1] if pwm_max is None else pwm_max)
        try:
            return RotorParams.model_validate(vals)
        except ValidationError as err:  # reworded: field, rule, and the fitted values
            detail = validation_message(err) or str(err)
            raise InputError(
                f"identified rotor from {self.source} is refused by RotorParams: {detail} "
                f"(fitted values: {', '.join(f'{k} = {v:.6g}' for k, v in vals.items())})"
            ) from None

    def to_dict(self) -> dict[str, Any]:
        """Plain-data summary (JSON-ready)."""
        return {
            "source": self.source,
            "pwm_range_us": list(self.pwm_range_us),
            "moment_source": self.moment_source,
            "motor_efficiency": self.motor_efficiency,
            "fits": {
                k: {"equation": FIT_NAMES[k], "slope": f.slope, "intercept": f.intercept,
                    "slope_ci": list(f.slope_ci), "intercept_ci": list(f.intercept_ci),
                    "r2": f.r2, "n": f.n, "n_levels": f.n_levels}
                for k, f in self.fits.items()
            },
            "values": self.values(),
            "unfitted": dict(self.unfitted),
            "power_to_torque_ratio": self.power_to_torque_ratio,
            "warnings": list(self.warnings),
            "notes": list(self.notes),
        }


def _try_fit(key: str, fits: dict[str, LinearFit], unfitted: dict[str, str], x: NDArray[np.float64],
             y: NDArray[np.float64], *, origin: bool, x_label: str, y_label: str,
             confidence: float, what: str) -> LinearFit | None:
    try:
        if origin:
            f = fit_through_origin(x, y, name=FIT_NAMES[key], x_label=x_label, y_label=y_label,
                                   confidence=confidence)
        else:
            f = fit_line(x, y, name=FIT_NAMES[key], x_label=x_label, y_label=y_label,
                         confidence=confidence)
    except InputError as err:
        unfitted[key] = f"{what}: {err}"
        return None
    if not f.slope_significant:
        unfitted[key] = (
            f"the {what} carries no usable signal: slope {f.slope:.3g} with {100 * confidence:g} % "
            f"interval [{f.slope_ci[0]:.3g}, {f.slope_ci[1]:.3g}] is not above 0 (R^2 = {f.r2:.3f})"
        )
        return None
    fits[key] = f
    return f


def identify_rotor(
    data: RigData,
    *,
    motor_efficiency: float | None = None,
    moment_from: MomentSource = "auto",
    pwm_range: tuple[float, float] | None = None,
    confidence: float = 0.95,
    spin_threshold: float = 0.05,
    min_r2: float = 0.95,
) -> RotorIdentification:
    """Fit the rotor relations of Chapter 3 to rig data.

    Parameters
    ----------
    data : RigData
        From :func:`~quadmanip.identification.read_rig` or built from arrays.
    motor_efficiency : float, optional
        ``eta`` of ``M = eta V I / Omega`` when the moment comes from power;
        default the file's ``motor_efficiency`` metadata, else 1 (the thesis,
        with a warning).
    moment_from : {"auto", "torque", "power"}
        Drag-moment source: the torque column ("auto": when it carries a
        signal), or the electrical power.
    pwm_range : (float, float), optional
        Only rows with PWM inside [low, high] us are used.
    confidence : float
        Level of the confidence intervals.
    spin_threshold : float
        Without speed data, a row counts as turning when its thrust exceeds this
        fraction of the largest thrust.
    min_r2 : float
        Fits below this R^2 carry a warning.

    Raises
    ------
    InputError
        Nothing usable (no measurement columns, fewer than 3 PWM levels with
        the rotor turning), or bad options.
    """
    if moment_from not in ("auto", "torque", "power"):
        raise InputError(f"moment_from = {moment_from!r}: allowed auto, torque, power")
    if motor_efficiency is not None and not (math.isfinite(motor_efficiency)
                                              and 0 < motor_efficiency <= 1):
        raise InputError(f"motor_efficiency = {motor_efficiency!r}: allowed 0 < eta <= 1")
    src = data.source
    warns: list[str] = []
    notes: list[str] = list(data.notes)
    u = data.pwm_us
    use = u > 0
    if pwm_range is not None:
        lo, hi = (float(v) for v in pwm_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"pwm_range = {pwm_range!r}: need low < high [us]")
        use &= (u >= lo) & (u <= hi)
        notes.append(f"rows limited to PWM {lo:g}-{hi:g} us")
    om, thr = data.omega_rad_s, data.thrust_N
    if om is None and thr is None and data.torque_Nm is None and data.current_A is None:
        raise InputError(f"{src}: no measurement to fit (no speed, thrust, torque or power)")
    # Which rows have the rotor turning.
    turning = use.copy()
    if om is not None:
        known = np.isfinite(om)
        turning &= ~known | (om > 0)
        stopped = use & known & (om <= 0)
        if stopped.any():
            notes.append(f"{int(stopped.sum())} row(s) with zero speed left out")
    if thr is not None and (om is None or not np.isfinite(om[use]).all()):
        tmax = float(np.nanmax(np.where(use, thr, np.nan))) if use.any() else math.nan
        if math.isfinite(tmax) and tmax > 0:
            weak = use & np.isfinite(thr) & (thr < spin_threshold * tmax)
            if om is not None:
                weak &= ~np.isfinite(om)
            if weak.any():
                below = float(np.max(u[weak]))
                notes.append(
                    f"{int(weak.sum())} row(s) up to {below:g} us left out: the rotor was not "
                    f"turning (thrust < {100 * spin_threshold:g} % of the largest, "
                    f"{tmax / 9.80665e-3:.3g} gf)"
                )
            turning &= ~weak
    levels = np.unique(u[turning])
    if levels.size < 3:
        raise InputError(
            f"{src}: {levels.size} PWM level(s) with the rotor turning "
            f"({', '.join(f'{v:g}' for v in levels) or 'none'} us); the fits need at least 3 "
            "distinct PWM levels"
        )
    if levels.size < 5:
        warns.append(f"only {levels.size} PWM levels: the confidence intervals are wide")
    pwm_range_used = (float(levels.min()), float(levels.max()))
    fits: dict[str, LinearFit] = {}
    unfitted: dict[str, str] = {}
    kw: dict[str, Any] = {"confidence": confidence}

    # Omega^2 = a u + b.
    f_om = None
    if om is None:
        unfitted["omega_sq"] = data.why_absent("omega_rad_s")
    else:
        sel = turning & np.isfinite(om)
        f_om = _try_fit("omega_sq", fits, unfitted, u[sel], om[sel] ** 2, origin=False,
                        x_label="PWM [us]", y_label="Omega^2 [rad^2/s^2]", what="speed column",
                        **kw)

    def omega_at(rows: NDArray[np.bool_]) -> tuple[NDArray[np.float64], int]:
        """Speed on rows: measured, else from the Omega^2 fit; count of fitted values."""
        w = np.full(u.size, np.nan) if om is None else om.copy()
        fill = rows & ~np.isfinite(w)
        if f_om is not None and fill.any():
            w2 = f_om.predict(u[fill])
            w[fill] = np.where(w2 > 0, np.sqrt(np.maximum(w2, 0.0)), np.nan)
            return w, int(fill.sum())
        return w, 0

    # F = c u + d.
    if thr is None:
        unfitted["thrust"] = data.why_absent("thrust_N")
    else:
        sel = turning & np.isfinite(thr)
        _try_fit("thrust", fits, unfitted, u[sel], thr[sel], origin=False, x_label="PWM [us]",
                 y_label="thrust F [N]", what="thrust column", **kw)

    # M = e u + h: torque, else eta V I / Omega.
    moment = None
    moment_source = "none"
    eta_used: float | None = None
    torque_reason = ""
    tq = data.torque_Nm
    if moment_from in ("auto", "torque"):
        if tq is None:
            torque_reason = data.why_absent("torque_Nm")
        else:
            sel = turning & np.isfinite(tq)
            tq_s = tq.copy()
            flipped = sel.any() and float(np.median(tq[sel])) < 0
            if flipped:
                tq_s = -tq_s  # the sign is the rotation direction; the moment's size is fitted
            probe: dict[str, LinearFit] = {}
            why: dict[str, str] = {}
            _try_fit("moment", probe, why, u[sel], tq_s[sel], origin=False, x_label="PWM [us]",
                     y_label="drag moment M [N m]", what="torque column", **kw)
            if "moment" in probe:
                fits["moment"] = probe["moment"]
                moment, moment_source = tq_s, "torque"
                if flipped:
                    notes.append("torque readings negative (rotation direction): magnitude used")
            else:
                torque_reason = why["moment"]
    power_reason = ""
    w_all, n_fitted_w = omega_at(turning)
    vi = None
    if data.voltage_V is not None and data.current_A is not None:
        vi = data.voltage_V * data.current_A
    if moment is None and moment_from in ("auto", "power"):
        if vi is None:
            power_reason = data.why_absent("power")
        elif not np.isfinite(w_all[turning]).any():
            power_reason = "V I / Omega needs the speed"
        else:
            eta = motor_efficiency if motor_efficiency is not None else data.motor_efficiency
            if eta is None:
                eta = 1.0
                warns.append(
                    "drag moment from raw electrical power, M = V I / Omega (efficiency 1, as the "
                    "thesis's Eq. Pi): this overestimates the moment (2.3-2.7x on the shared "
                    "RCbenchmark logs that also measure torque); give the motor efficiency"
                )
            with np.errstate(invalid="ignore", divide="ignore"):
                m_p = eta * vi / w_all
            sel = turning & np.isfinite(m_p)
            probe = {}
            why = {}
            _try_fit("moment", probe, why, u[sel], m_p[sel], origin=False, x_label="PWM [us]",
                     y_label="drag moment M [N m]", what="electrical power V I / Omega", **kw)
            if "moment" in probe:
                fits["moment"] = probe["moment"]
                moment, moment_source, eta_used = m_p, f"power (efficiency {eta:g})", eta
                if torque_reason and moment_from == "auto":
                    notes.append(f"torque not used ({torque_reason}); moment from V I / Omega")
            else:
                power_reason = why["moment"]
    if moment is None:
        reasons = [r for r in (torque_reason if moment_from != "power" else "",
                               power_reason if moment_from != "torque" else "") if r]
        unfitted["moment"] = "; ".join(reasons) or "no drag-moment data"

    # Diagnostic: what raw electrical power would have given, where torque is measured.
    ratio = None
    if moment_source == "torque" and vi is not None:
        assert moment is not None
        sel = turning & np.isfinite(w_all) & np.isfinite(vi) & np.isfinite(moment)
        if sel.sum() >= 3 and float(np.sum(moment[sel])) > 0:
            ratio = float(np.sum(vi[sel] / w_all[sel]) / np.sum(moment[sel]))
            eff = float(np.sum(moment[sel] * w_all[sel]) / np.sum(vi[sel]))
            notes.append(
                f"raw electrical power V I / Omega would give {ratio:.2f}x the measured moment "
                f"(mean motor+ESC efficiency sum(M Omega) / sum(V I) = {eff:.2f})"
            )

    # K_F, K_M through the origin on Omega^2.
    if n_fitted_w:
        notes.append(f"{n_fitted_w} row(s) without a measured speed use Omega from the "
                     "Omega^2 = a u + b fit for K_F, K_M")
    w2 = w_all**2
    has_speed = bool(np.isfinite(w2[turning]).any())
    for key, y, label, qty in (("K_F", thr, "thrust F [N]", "thrust"),
                               ("K_M", moment, "drag moment M [N m]", "drag moment")):
        needs = ([] if has_speed else ["the speed"]) + ([] if y is not None else [f"the {qty}"])
        if needs:
            unfitted[key] = "needs " + " and ".join(needs)
            continue
        assert y is not None
        sel = turning & np.isfinite(w2) & np.isfinite(y)
        if not sel.any():
            unfitted[key] = f"no row has both the speed and the {qty}"
            continue
        _try_fit(key, fits, unfitted, w2[sel], y[sel], origin=True,
                 x_label="Omega^2 [rad^2/s^2]", y_label=label, what=f"{qty} vs Omega^2 data", **kw)

    for key, f in fits.items():
        if f.r2 < min_r2:
            warns.append(f"{FIT_NAMES[key]}: R^2 = {f.r2:.3f} < {min_r2}: the relation is not "
                         "linear over this PWM range (narrow it with pwm_range?)")
    return RotorIdentification(
        source=src, fits=fits, unfitted=unfitted, pwm_range_us=pwm_range_used,
        moment_source=moment_source, motor_efficiency=eta_used, warnings=tuple(warns),
        notes=tuple(notes), power_to_torque_ratio=ratio,
    )


def identified_params(
    result: RotorIdentification,
    base: SystemParams,
    rotors: Sequence[int] = (1, 2, 3, 4),
    *,
    pwm_min: float | None = None,
    pwm_max: float | None = None,
    fill_from_base: bool = False,
) -> SystemParams:
    """``base`` with the identified rotor in place of rotors ``rotors`` (1-based, thesis numbering).

    Raises
    ------
    InputError
        Bad rotor numbers, missing fits (without ``fill_from_base``) or values
        the parameter records refuse.
    """
    idx = sorted(set(int(r) for r in rotors))
    if not idx or any(r not in (1, 2, 3, 4) for r in idx):
        raise InputError(f"rotors = {list(rotors)!r}: allowed rotor numbers 1-4")
    data = base.model_dump(mode="python")
    new_rotors = list(data["rotors"])
    for r in idx:
        fill = base.rotors[r - 1] if fill_from_base else None
        rotor = result.rotor_params(pwm_min=pwm_min, pwm_max=pwm_max, fill_from=fill)
        new_rotors[r - 1] = rotor.model_dump(mode="python")
    data["rotors"] = new_rotors
    which = ", ".join(str(r) for r in idx)
    data["name"] = f"{base.name}+identified"
    filled = [FIT_NAMES[k] for k in FIT_NAMES if k not in result.fits]
    data["description"] = (
        f"{base.description} | rotor(s) {which} identified from {result.source}"
        + (f" (from the base: {', '.join(filled)})" if filled and fill_from_base else "")
    )
    try:
        return params_from_dict(data, origin=f"identified rotor from {result.source}")
    except ParameterError as err:
        raise InputError(str(err)) from None


def identified_toml(result: RotorIdentification, params: SystemParams,
                    rotors: Sequence[int] = (1, 2, 3, 4)) -> str:
    """TOML of ``params`` (:func:`quadmanip.params.dump_toml`) headed by a fit report."""
    head = [f"# Rotor identification (quadmanip identify rotor) from {result.source}",
            f"# rotors replaced: {', '.join(str(r) for r in rotors)}; PWM range of the data "
            f"{result.pwm_range_us[0]:g}-{result.pwm_range_us[1]:g} us; drag moment from "
            f"{result.moment_source}"]
    for f in result.fits.values():
        head.append("# " + f.summary())
    for k, why in result.unfitted.items():
        head.append(f"# NOT FITTED {FIT_NAMES[k]}: {why}")
    for w in result.warnings:
        head.append(f"# warning: {w}")
    head = [" ".join(h.split()) for h in head]  # one comment line each
    return "\n".join(head) + "\n\n" + dump_toml(params)
