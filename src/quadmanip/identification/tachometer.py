"""Acoustic tachometer: rotor speed from a microphone recording of blade passages.

Chapter 3, "Angular Speed Identification": a microphone 2 cm above the propeller
tip records one suction pulse per blade passage; the blade-passage period
``T_p`` gives the rotor speed.  The thesis writes Eq. (w), ``Omega = pi / T_p``,
for its two-blade propellers; for ``n`` blades this is

    Omega = 2 pi / (n T_p)        [rad/s].

Method (why each step is there)
-------------------------------
1. **Hum.**  Mains hum (50/60 Hz and harmonics) is often louder than the pulses
   and is exactly what a naive FFT peak locks onto.  Each mains family is
   detected from a narrow spectral line near its nominal frequency (at least
   10 dB above the local spectrum), its exact frequency is measured, and its
   harmonics up to ``hum_max_hz`` are removed with narrow zero-phase notches.
   A slow rumble high-pass removes DC and wind noise.
2. **Period, octave-safe.**  The normalised square difference function
   (NSDF, McLeod & Wyvill 2005, "A smarter way to find pitch") of each analysis
   window is searched for its *key maxima* (the highest point of each positive
   lobe) inside the allowed speed range; the chosen period is the **shortest**
   lag whose key maximum reaches ``octave_threshold`` (0.8) of the highest one.
   Uneven blades make the signal exactly periodic only once per revolution, so
   the highest maximum is often at ``n T_p`` (autocorrelation and harmonic sums
   then read ``Omega / 2``); a pulse train is not periodic at ``T_p / 2``, so
   the x2 error of FFT peaks on strong harmonics cannot occur either.
3. **Refinement.**  Each window is split into sub-windows (1 s for 5 s
   windows); in each, the NSDF peaks at ``k T_p`` (k = 1..16) are located with
   parabolic interpolation and ``T_p`` is their least-squares slope, which
   divides the lag error by ~k.  The window speed is the mean over its
   sub-windows (the time-mean speed, also under a slow speed drift).
4. **Uncertainty.**  ``uncertainty_rad_s`` is the standard uncertainty (1 sigma)
   of the mean: the scatter of the sub-window speeds over sqrt(N), combined with
   the regression standard errors.

The thesis's procedure (skip the first 30 s until the motor is steady, record
5 s, repeat three times and average) maps to ``skip_s=30``, ``window_s=5`` and
three recordings averaged with :func:`combine_repetitions` (or ``windows=3``
consecutive windows of one recording); the constants ``THESIS_*`` hold it.

Bad input raises :class:`quadmanip.errors.InputError` (silence, no periodicity,
too short, non-finite samples, impossible options); doubtful input (clipping,
weak periodicity, speed changing between windows, a blade rate on a mains
notch, a result at the edge of the search range) is reported in
``RotorSpeed.warnings``.
"""

from __future__ import annotations

import math
import warnings as _warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import fft as sfft
from scipy import signal as sps
from scipy.io import wavfile

from ..errors import InputError

__all__ = [
    "THESIS_REPETITIONS",
    "THESIS_SKIP_S",
    "THESIS_WINDOW_S",
    "Recording",
    "RotorSpeed",
    "combine_repetitions",
    "estimate_rotor_speed",
    "read_wav",
    "rotor_speed_from_wav",
]

#: Thesis procedure (Chapter 3): start recording 30 s after the motor starts ...
THESIS_SKIP_S = 30.0
#: ... record the suction pulses for 5 s ...
THESIS_WINDOW_S = 5.0
#: ... repeat three times for each PWM and average.
THESIS_REPETITIONS = 3

#: Periodicity (NSDF value at the chosen period) below which no speed is returned.
MIN_CLARITY = 0.03
#: Periodicity below which the result carries a warning.
WEAK_CLARITY = 0.15
#: Fraction of samples at full scale above which the recording is reported as clipped.
CLIP_FRACTION = 1e-3


@dataclass(frozen=True)
class Recording:
    """A mono sound recording.

    Attributes
    ----------
    samples : ndarray
        Samples, float64 (a WAV file's integers are scaled to [-1, 1)).
    fs : float
        Sampling rate [Hz].
    full_scale : float or None
        The largest representable magnitude (1.0 for WAV files), used to detect
        clipping and silence; None when unknown.
    source : str
        File name or ``"<array>"``, used in messages.
    notes : tuple of str
        How the channels were mixed (an inverted channel), carried into the result.
    """

    samples: NDArray[np.float64]
    fs: float
    full_scale: float | None = None
    source: str = "<array>"
    notes: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        """Length of the recording [s]."""
        return len(self.samples) / self.fs


@dataclass(frozen=True)
class RotorSpeed:
    """Rotor speed measured by the acoustic tachometer.

    Attributes
    ----------
    omega_rad_s : float
        Mean rotor speed over the analysed windows [rad/s], Eq. (w) for n blades.
    uncertainty_rad_s : float
        Standard uncertainty (1 sigma) of ``omega_rad_s`` [rad/s].
    blades : int
        Number of blades (pulses per revolution).
    window_omegas_rad_s : tuple of float
        Speed of each analysed window (or repetition) [rad/s].
    clarity : float
        Periodicity of the pulse train at the chosen period (NSDF, 0..1).
    hum_hz : tuple of float
        Fundamentals of the mains hum families found and removed [Hz].
    warnings : tuple of str
        Doubts about the input or the result; empty when none.
    notes : tuple of str
        What was done (hum removed, windows used), for the record.
    source : str
        Where the samples came from.
    """

    omega_rad_s: float
    uncertainty_rad_s: float
    blades: int
    window_omegas_rad_s: tuple[float, ...]
    clarity: float
    hum_hz: tuple[float, ...] = ()
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    source: str = "<array>"

    @property
    def rpm(self) -> float:
        """Rotor speed [rev/min]."""
        return self.omega_rad_s * 60.0 / (2.0 * math.pi)

    @property
    def uncertainty_rpm(self) -> float:
        """Standard uncertainty of :attr:`rpm` [rev/min]."""
        return self.uncertainty_rad_s * 60.0 / (2.0 * math.pi)

    @property
    def blade_rate_hz(self) -> float:
        """Blade-passage frequency ``1 / T_p`` [Hz]."""
        return self.blades * self.omega_rad_s / (2.0 * math.pi)

    @property
    def period_s(self) -> float:
        """Blade-passage period ``T_p`` [s]."""
        return 1.0 / self.blade_rate_hz

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON-ready)."""
        return {
            "omega_rad_s": self.omega_rad_s,
            "rpm": self.rpm,
            "uncertainty_rad_s": self.uncertainty_rad_s,
            "blades": self.blades,
            "blade_rate_hz": self.blade_rate_hz,
            "window_omegas_rad_s": list(self.window_omegas_rad_s),
            "clarity": self.clarity,
            "hum_hz": list(self.hum_hz),
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "source": self.source,
        }


# --------------------------------------------------------------------------- input


def mix_channels(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """Mono from ``(n, channels)`` samples: the mean after aligning every channel's
    polarity with the strongest one.

    A stereo recording whose channels have opposite polarity (a microphone wired
    inverted, a differential pair) averages to near silence and was reported as
    silent (issue 16); a channel correlated at < -0.3 with the strongest is inverted
    first, with a note.
    """
    if x.ndim != 2 or x.shape[1] == 1:
        return x.reshape(-1), ()
    energy = np.einsum("ij,ij->j", x, x)
    ref = int(np.argmax(energy))
    notes = []
    y = x.copy()
    for j in range(x.shape[1]):
        if j == ref or energy[j] == 0 or energy[ref] == 0:
            continue
        corr = float(x[:, j] @ x[:, ref] / math.sqrt(energy[j] * energy[ref]))
        if corr < -0.3:
            y[:, j] = -y[:, j]
            notes.append(f"channel {j + 1} has the opposite polarity of channel {ref + 1} "
                         f"(correlation {corr:.2f}): inverted before averaging")
    return y.mean(axis=1), tuple(notes)


def read_wav(path: str | Path) -> Recording:
    """Read a WAV file as a mono :class:`Recording` scaled to full scale 1.0.

    Integer samples are divided by 2^(bits-1) (unsigned 8-bit is centred first);
    float files are taken as they are.  Several channels are averaged (a note in
    the result says so).

    Raises
    ------
    InputError
        If the file is missing, not a WAV file, or empty.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"recording {str(path)!r}: no such file")
    try:
        with _warnings.catch_warnings():
            # scipy warns about unknown chunks (LIST, metadata): harmless here.
            _warnings.simplefilter("ignore", wavfile.WavFileWarning)
            fs, data = wavfile.read(p)
    except (ValueError, EOFError, OSError) as err:
        raise InputError(f"recording {str(path)!r}: not a readable WAV file ({err})") from None
    arr = np.asarray(data)
    if arr.dtype.kind == "u":
        bits = 8 * arr.dtype.itemsize
        x = (arr.astype(np.float64) - 2.0 ** (bits - 1)) / 2.0 ** (bits - 1)
    elif arr.dtype.kind == "i":
        x = arr.astype(np.float64) / 2.0 ** (8 * arr.dtype.itemsize - 1)
    else:
        x = arr.astype(np.float64)
    if x.size == 0:
        raise InputError(f"recording {str(path)!r}: the file holds no samples")
    x, notes = mix_channels(x)
    return Recording(samples=x, fs=float(fs), full_scale=1.0, source=str(path), notes=notes)


def _as_recording(samples: ArrayLike | Recording, fs: float | None,
                  full_scale: float | None) -> Recording:
    if isinstance(samples, Recording):
        if fs is not None and fs != samples.fs:
            raise InputError(f"fs = {fs!r}: a Recording carries its own rate ({samples.fs} Hz)")
        return samples
    if fs is None:
        raise InputError("fs: the sampling rate [Hz] is required with an array of samples")
    x = np.asarray(samples, dtype=np.float64)
    notes: tuple[str, ...] = ()
    if x.ndim == 2:
        # (n, channels) as WAV files store them; a single row/column is mono.
        x, notes = mix_channels(x if x.shape[0] >= x.shape[1] else x.T)
    if x.ndim != 1:
        raise InputError(f"samples: shape {x.shape} not allowed (1-D, or 2-D samples x channels)")
    return Recording(samples=x, fs=float(fs), full_scale=full_scale, notes=notes)


def _check_recording(rec: Recording) -> list[str]:
    """Validate samples; return warnings (clipping).  Raise for unusable input."""
    x = rec.samples
    if not (math.isfinite(rec.fs) and rec.fs > 0):
        raise InputError(f"fs = {rec.fs!r}: must be a positive finite sampling rate [Hz]")
    if x.size == 0:
        raise InputError(f"{rec.source}: no samples")
    bad = ~np.isfinite(x)
    if bad.any():
        raise InputError(
            f"{rec.source}: {int(bad.sum())} non-finite samples (first at index "
            f"{int(np.argmax(bad))}); samples must be finite"
        )
    peak = float(np.max(np.abs(x)))
    if peak == 0.0 or float(np.ptp(x)) == 0.0:
        raise InputError(f"{rec.source}: silent (all samples equal); no blade passages to time")
    if rec.full_scale is not None:
        rms = float(np.sqrt(np.mean((x - x.mean()) ** 2)))
        level_db = 20.0 * math.log10(max(rms, 1e-300) / rec.full_scale)
        if level_db < -90.0:
            raise InputError(
                f"{rec.source}: silent (RMS {level_db:.0f} dBFS, below -90 dBFS); "
                "check the microphone and its gain"
            )
    warns: list[str] = []
    top = rec.full_scale if rec.full_scale is not None else peak
    at_top = np.abs(x) >= top * (1.0 - (1e-3 if rec.full_scale is not None else 1e-9))
    frac = float(np.mean(at_top))
    if frac > CLIP_FRACTION and (rec.full_scale is None or peak >= 0.99 * rec.full_scale):
        warns.append(
            f"clipped: {100 * frac:.2g} % of the samples are at full scale; pulse timing "
            "usually survives, but lower the microphone gain for a clean measurement"
        )
    return warns


# --------------------------------------------------------------------------- signal processing


def _nsdf(x: NDArray[np.float64], max_lag: float, up: int = 1) -> NDArray[np.float64]:
    """Normalised square difference function n'(tau) (McLeod & Wyvill 2005).

    ``n'(tau) = 2 r(tau) / m(tau)``: r the autocorrelation, m the summed energy
    of the two overlapping parts; 1 means the signal repeats exactly after tau.
    Returned on the lag grid ``tau = j / up`` samples, j = 0..max_lag*up: with
    ``up > 1`` the autocorrelation is band-limited interpolated (zero-padded
    spectrum), which keeps short periods (a few samples) resolvable.
    """
    n = len(x)
    max_lag = min(max_lag, n - 1.0)
    nfft = sfft.next_fast_len(int(n + max_lag + 1), real=True)
    spec = sfft.rfft(x, nfft)
    power = spec.real**2 + spec.imag**2
    j_max = int(max_lag * up)
    r = sfft.irfft(power, nfft * up)[: j_max + 1] * up
    cs = np.concatenate(([0.0], np.cumsum(x * x)))
    tau = np.arange(j_max + 1) / up
    grid = np.arange(n + 1, dtype=np.float64)
    m = np.interp(n - tau, grid, cs) + (cs[n] - np.interp(tau, grid, cs))
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(m > 0, 2.0 * r / m, 0.0)
    return out


def _parabolic(y: NDArray[np.float64], i: int) -> float:
    """Sub-sample offset of the extremum at index i from a parabola through i-1, i, i+1."""
    if i <= 0 or i >= len(y) - 1:
        return 0.0
    a, b, c = y[i - 1], y[i], y[i + 1]
    den = a - 2.0 * b + c
    if den == 0.0:
        return 0.0
    return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))


def _key_maxima(d: NDArray[np.float64], lo: int,
                hi: int) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Key maxima of the NSDF (the highest point of each positive lobe), index in [lo, hi].

    McLeod & Wyvill's rule: the zero-lag lobe, up to the first non-positive
    value, is not a period; each later lobe above zero offers one candidate.
    """
    pos = d > 0
    if pos.all():
        return np.empty(0, dtype=np.intp), np.empty(0)
    first_neg = int(np.argmax(~pos))
    peaks, _ = sps.find_peaks(d, height=0.0)
    peaks = peaks[peaks > first_neg]
    if peaks.size == 0:
        return peaks, np.empty(0)
    # Lobe number of each lag: it increases at each rise through zero.
    lobe = np.cumsum(np.concatenate(([0], (pos[1:] & ~pos[:-1]).astype(np.int64))))
    ids = lobe[peaks]
    vals = d[peaks]
    bounds = np.flatnonzero(np.diff(ids)) + 1
    keep = [int(g[0] + np.argmax(vals[g])) for g in np.split(np.arange(len(peaks)), bounds)]
    kp = peaks[keep]
    sel = (kp >= lo) & (kp <= hi)
    return kp[sel], d[kp[sel]]


def _detect_hum(x: NDArray[np.float64], fs: float, nominal: float) -> float | None:
    """Measured mains frequency of the family at ``nominal`` Hz, or None when absent.

    A harmonic m (1, 2, 3) is a hum line when the spectrum within +-0.25 m Hz of
    m x nominal (the grid's frequency tolerance) peaks 10 dB above both the
    median spectrum around it and the spectrum 1.5 Hz to either side (a skirt of
    a nearby rotor line is not a line), and carries at least -50 dB of the
    record's power.  The family is present when its fundamental is such a line,
    or when two harmonics are, at the same fundamental (within 0.05 Hz): a rotor
    line rarely sits on two mains harmonics at once.  The frequency is read from
    the strongest line (interpolated peak, divided by its order).
    """
    seg = x[: int(min(len(x), 10.0 * fs))]
    n = len(seg)
    if n < int(1.0 * fs) or 3.5 * nominal >= fs / 2:
        return None
    nfft = sfft.next_fast_len(4 * n, real=True)
    spec = np.abs(sfft.rfft(seg * np.hanning(n), nfft)) ** 2
    df = fs / nfft
    total = float(np.sum(spec)) * (n / nfft)
    side = max(1.5, 6.0 * fs / n)  # beyond the Hann main lobe
    lines: dict[int, tuple[float, float]] = {}  # order -> (ratio, fundamental)
    for m in (1, 2, 3):
        f0 = m * nominal
        i_lo, i_hi = int((f0 - 0.25 * m) / df), int((f0 + 0.25 * m) / df) + 1
        k = i_lo + int(np.argmax(spec[i_lo:i_hi]))
        if k in (i_lo, i_hi - 1):
            continue  # rising towards something outside the tolerance band: not a hum line
        fk = k * df
        ref = np.concatenate((spec[int((fk - 8.0) / df): int((fk - side) / df)],
                              spec[int((fk + side) / df): int((fk + 8.0) / df)]))
        w = max(1, int(0.5 / df))
        i_m, i_p = int(round((fk - side) / df)), int(round((fk + side) / df))
        flank = max(spec[i_m - w: i_m + 1].max(), spec[i_p: i_p + w + 1].max())
        ratio = spec[k] / max(float(np.median(ref)), float(flank), 1e-300)
        if ratio >= 10.0 and spec[k] >= 1e-5 * total:
            f_peak = (k + _parabolic(np.log(spec[k - 1: k + 2] + 1e-300), 1)) * df
            lines[m] = (ratio, f_peak / m)
    if not lines:
        return None
    best = max(lines.values())
    agree = [m for m, (_, f) in lines.items() if abs(f - best[1]) < 0.05]
    if 1 in lines or len(agree) >= 2:
        return best[1]
    return None


def _subtract_tones(y: NDArray[np.float64], fs: float, freqs: Sequence[float],
                    block_s: float = 1.0) -> NDArray[np.float64]:
    """Subtract least-squares sinusoids at ``freqs``, refitted in overlapping 1 s blocks.

    Each block gets its own amplitude and phase per frequency (slow hum
    fluctuations and a residual frequency error are followed); the fits are
    blended with Hann weights normalised to sum to one.  Unlike narrow notch
    filters this leaves no start-up transients at the ends of the record.
    """
    n = len(y)
    blk = int(min(n, max(64, block_s * fs)))
    hop = max(1, blk // 2)
    starts = list(range(0, max(1, n - blk) + 1, hop))
    if starts[-1] + blk < n:
        starts.append(n - blk)
    win = np.hanning(blk + 2)[1:-1]
    fit = np.zeros(n)
    wsum = np.zeros(n)
    for s0 in starts:
        seg = y[s0: s0 + blk]
        t = (s0 + np.arange(blk)) / fs
        model = np.zeros(blk)
        for f in freqs:
            w = 2.0 * math.pi * f * t
            c, s_ = np.cos(w), np.sin(w)
            g = np.array([[c @ c, c @ s_], [c @ s_, s_ @ s_]])
            if abs(np.linalg.det(g)) < 1e-9 * blk * blk:
                continue
            a, b = np.linalg.solve(g, np.array([c @ seg, s_ @ seg]))
            model += a * c + b * s_
        fit[s0: s0 + blk] += win * model
        wsum[s0: s0 + blk] += win
    return y - fit / np.maximum(wsum, 1e-12)


def _preprocess(x: NDArray[np.float64], fs: float, f_bp_min: float, mains_hz: Sequence[float],
                hum_max_hz: float) -> tuple[NDArray[np.float64], list[float], list[float]]:
    """Remove DC/rumble and mains hum; return (signal, hum fundamentals, removed frequencies)."""
    y = x - x.mean()
    hums: list[float] = []
    removed: list[float] = []
    # Hum first: a filter would distort the sinusoids near the ends of the record.
    for nominal in mains_hz:
        f_h = _detect_hum(y, fs, float(nominal))
        if f_h is None:
            continue
        hums.append(f_h)
        fam = [m * f_h for m in range(1, int(min(hum_max_hz, 0.45 * fs) / f_h) + 1)]
        y = _subtract_tones(y, fs, fam)
        removed.extend(fam)
    f_hp = min(20.0, 0.5 * f_bp_min)
    if f_hp > 0.5 and len(y) > 64:
        sos = sps.butter(2, f_hp, btype="highpass", fs=fs, output="sos")
        y = sps.sosfiltfilt(sos, y, padlen=min(len(y) - 1, int(0.5 * fs)))
    # Smooth band limit (raised cosine from 0.38 to 0.48 fs, zero phase): content at
    # the Nyquist frequency would give the interpolated NSDF sinc ripples that look
    # like short periods.  Blade rates stop at 0.4 fs, so nothing needed is lost.
    spec = sfft.rfft(y)
    f = sfft.rfftfreq(len(y), 1.0 / fs)
    taper = np.clip((0.48 * fs - f) / (0.10 * fs), 0.0, 1.0)
    spec *= 0.5 - 0.5 * np.cos(math.pi * taper)
    y = sfft.irfft(spec, len(y))
    return y, hums, removed


@dataclass(frozen=True)
class _Coarse:
    lag: float          # samples
    clarity: float
    best_lag: float     # lag of the highest key maximum (samples)
    best_value: float


def _upsampling(lag: float) -> int:
    """Lag-grid refinement so that a period spans at least ~24 grid points."""
    return int(min(8, max(1, math.ceil(24.0 / max(lag, 1e-9)))))


def _coarse_period(y: NDArray[np.float64], lag_min: float, lag_max: float,
                   octave_threshold: float) -> _Coarse | None:
    """Octave-safe period of one window: shortest key maximum >= threshold x highest."""
    up = _upsampling(lag_min)
    d = _nsdf(y, lag_max * 1.05 + 2, up)
    idx, vals = _key_maxima(d, int(math.floor(lag_min * 0.98 * up)),
                            int(math.ceil(lag_max * 1.02 * up)))
    if idx.size == 0:
        return None
    best = int(np.argmax(vals))
    chosen = int(np.argmax(vals >= octave_threshold * vals[best]))
    i = int(idx[chosen])
    return _Coarse(lag=(i + _parabolic(d, i)) / up, clarity=float(vals[chosen]),
                   best_lag=float(idx[best]) / up, best_value=float(vals[best]))


def _refine_period(y: NDArray[np.float64], lag0: float,
                   max_multiple: int = 16) -> tuple[float, float, float] | None:
    """Least-squares period from the NSDF peaks at k * T (k = 1..K); (lag, stderr, clarity).

    Lags in samples.  The search for the k-th peak is +-T/4 around k times the
    running estimate, so it cannot jump to another multiple.
    """
    n = len(y)
    k_max = int(min(max_multiple, max(1, (n / 3.0) // lag0)))
    up = _upsampling(lag0)
    d = _nsdf(y, (k_max + 0.5) * lag0 + 2, up)
    half = max(2.0, 0.25 * lag0 * up)
    ks: list[int] = []
    lags: list[float] = []
    vals: list[float] = []
    period = lag0 * up
    for k in range(1, k_max + 1):
        centre = k * period
        lo = max(1, int(math.floor(centre - half)))
        hi = min(len(d) - 2, int(math.ceil(centre + half)))
        if hi - lo < 2:
            break
        i = lo + int(np.argmax(d[lo: hi + 1]))
        if i in (lo, hi) or d[i] <= 0:
            continue  # no peak inside the search interval (noise or drift): skip this multiple
        ks.append(k)
        lags.append(i + _parabolic(d, i))
        vals.append(float(d[i]))
        ka, la = np.asarray(ks, float), np.asarray(lags)
        period = float(np.dot(ka, la) / np.dot(ka, ka))
    if not ks:
        return None
    ka, la = np.asarray(ks, float), np.asarray(lags)
    if len(ks) >= 2:
        res = la - period * ka
        se = math.sqrt(float(np.dot(res, res)) / (len(ks) - 1) / float(np.dot(ka, ka)))
    else:
        se = 0.1  # one peak: parabolic interpolation is good to about a tenth of a grid step
    return period / up, se / up, float(np.mean(vals))


# --------------------------------------------------------------------------- public API


def estimate_rotor_speed(
    samples: ArrayLike | Recording,
    fs: float | None = None,
    blades: int = 2,
    *,
    skip_s: float = 0.0,
    window_s: float = THESIS_WINDOW_S,
    windows: int | None = None,
    rpm_range: tuple[float, float] | None = None,
    mains_hz: Sequence[float] = (50.0, 60.0),
    hum_max_hz: float = 1000.0,
    octave_threshold: float = 0.6,
    full_scale: float | None = None,
) -> RotorSpeed:
    """Rotor speed from a recording of blade passages (Chapter 3, Eq. (w) for n blades).

    Parameters
    ----------
    samples : array_like or Recording
        Sound samples (1-D, or samples x channels: channels are averaged), or a
        :class:`Recording` from :func:`read_wav`.
    fs : float, optional
        Sampling rate [Hz]; required with an array.
    blades : int
        Blades per propeller: pulses per revolution (the thesis's props: 2).
    skip_s : float
        Seconds skipped at the start (the thesis: 30 s for the motor to settle).
    window_s : float
        Length of each analysis window [s] (the thesis: 5 s).
    windows : int, optional
        Number of consecutive windows to analyse and average; default as many
        full windows as the recording holds after ``skip_s`` (at least one; a
        shorter remainder is analysed whole, with a warning).
    rpm_range : (float, float), optional
        Allowed rotor speeds [rev/min]; default 600 rpm up to what the sampling
        rate resolves (blade rate <= 0.4 fs), at most 60 000 rpm.
    mains_hz : sequence of float
        Nominal mains frequencies whose hum is detected and removed.
    hum_max_hz : float
        Highest hum harmonic removed [Hz].
    octave_threshold : float
        A shorter period is preferred when its periodicity reaches this fraction
        of the best one (0.8: blades whose pulses differ by up to 2x in
        amplitude still read as separate passages).
    full_scale : float, optional
        Largest representable magnitude of the array (for clipping and silence
        checks); WAV recordings carry 1.0.

    Returns
    -------
    RotorSpeed

    Raises
    ------
    InputError
        Non-finite or silent samples, recording too short, impossible options,
        or no blade-passage periodicity in the allowed range.
    """
    rec = _as_recording(samples, fs, full_scale)
    if (isinstance(blades, bool) or not isinstance(blades, int | np.integer)
            or not 1 <= blades <= 16):
        raise InputError(f"blades = {blades!r}: must be an integer from 1 to 16")
    blades = int(blades)
    for name, val in (("skip_s", skip_s), ("window_s", window_s), ("hum_max_hz", hum_max_hz)):
        if not (isinstance(val, int | float) and math.isfinite(val)) or val < 0:
            raise InputError(f"{name} = {val!r}: must be a finite number >= 0")
    if window_s <= 0:
        raise InputError(f"window_s = {window_s!r}: must be > 0 s")
    if not 0.5 <= octave_threshold <= 1.0:
        raise InputError(f"octave_threshold = {octave_threshold!r}: allowed 0.5 to 1.0")
    if windows is not None and (isinstance(windows, bool) or not isinstance(windows, int)
                                or windows < 1):
        raise InputError(f"windows = {windows!r}: must be a positive integer (or None: all)")
    warns = _check_recording(rec)
    fs_ = rec.fs
    rpm_hi_nyq = 0.4 * fs_ * 60.0 / blades
    if rpm_range is None:
        rpm_lo, rpm_hi = 600.0, min(60000.0, rpm_hi_nyq)
        if rpm_hi <= rpm_lo:
            raise InputError(
                f"fs = {fs_} Hz: too low to time {blades}-blade passages above 600 rpm")
    else:
        rpm_lo, rpm_hi = (float(v) for v in rpm_range)
        if not (math.isfinite(rpm_lo) and math.isfinite(rpm_hi) and 0 < rpm_lo < rpm_hi):
            raise InputError(f"rpm_range = {rpm_range!r}: need 0 < low < high [rev/min]")
        if rpm_hi > rpm_hi_nyq:
            raise InputError(
                f"rpm_range = {rpm_range!r}: {rpm_hi:g} rpm with {blades} blades is a blade rate "
                f"of {rpm_hi * blades / 60:.0f} Hz, above 0.4 x fs = {0.4 * fs_:.0f} Hz; "
                f"allowed up to {rpm_hi_nyq:.0f} rpm at this sampling rate"
            )
    f_bp_min, f_bp_max = rpm_lo * blades / 60.0, rpm_hi * blades / 60.0
    lag_min, lag_max = fs_ / f_bp_max, fs_ / f_bp_min

    start = int(round(skip_s * fs_))
    avail = len(rec.samples) - start
    avail_s = avail / fs_
    min_len = max(4.0 * lag_max, 0.05 * fs_)
    if avail < min_len:
        raise InputError(
            f"{rec.source}: {rec.duration_s:.3g} s long; after skipping {skip_s:g} s there are "
            f"{max(avail_s, 0):.3g} s, need at least {min_len / fs_:.3g} s (4 periods of the "
            f"slowest allowed speed, {rpm_lo:g} rpm)"
        )
    win = int(round(window_s * fs_))
    n_fit = avail // win
    if windows is None:
        n_win = max(1, n_fit)
    else:
        n_win = windows
        if windows > n_fit:
            raise InputError(
                f"{rec.source}: {avail_s:.3g} s after skipping {skip_s:g} s; {windows} windows of "
                f"{window_s:g} s need {windows * window_s:g} s"
            )
    notes: list[str] = list(rec.notes)
    if n_fit == 0:
        win = avail
        notes.append(
            f"recording shorter than one window: analysed {avail_s:.3g} s instead of {window_s:g} s"
        )
    # Filter with up to 1 s of the neighbouring samples so the filters' start-up
    # transients fall outside the analysed windows.
    end = start + n_win * win
    lo, hi = max(0, start - int(fs_)), min(len(rec.samples), end + int(fs_))
    y, hums, notch_f = _preprocess(rec.samples[lo:hi], fs_, f_bp_min, mains_hz, hum_max_hz)
    y = y[start - lo: end - lo]
    for f_h in hums:
        notes.append(f"mains hum at {f_h:.2f} Hz removed (harmonics up to {hum_max_hz:g} Hz)")

    win_omegas: list[float] = []
    sub_omegas: list[float] = []
    sub_se: list[float] = []
    clarities: list[float] = []
    for w in range(n_win):
        yw = y[w * win: (w + 1) * win]
        coarse = _coarse_period(yw, lag_min, lag_max, octave_threshold)
        t_a, t_b = (start + w * win) / fs_, (start + (w + 1) * win) / fs_
        where = f"window {w + 1} ({t_a:.3g}-{t_b:.3g} s)"
        # Periodicity of white noise at a lag is ~N(0, 1/len): demand both an
        # absolute level and a margin far above that chance level.
        need = max(MIN_CLARITY, 8.0 / math.sqrt(len(yw)))
        if coarse is None or coarse.clarity < need:
            got = "none" if coarse is None else f"{coarse.clarity:.3f}"
            raise InputError(
                f"{rec.source}: no blade-passage periodicity in {where} between {rpm_lo:g} and "
                f"{rpm_hi:g} rpm (periodicity {got}, need >= {need:.3f}); is the rotor "
                "turning and the microphone near the blade tips?"
            )
        if coarse.best_lag > 1.5 * coarse.lag and coarse.best_value > 0:
            ratio = coarse.best_lag / coarse.lag
            notes.append(
                f"{where}: the signal repeats best every {ratio:.2f} blade periods "
                f"(uneven blades); the blade period was kept (periodicity "
                f"{coarse.clarity:.2f} vs {coarse.best_value:.2f})"
            )
        n_periods = len(yw) / coarse.lag
        if n_periods < 20:
            warns.append(f"{where}: only {n_periods:.0f} blade periods; use a longer window")
        sub_len = int(max(len(yw) / 5.0, 40.0 * coarse.lag, 3.0 * coarse.lag))
        n_sub = max(1, len(yw) // sub_len) if sub_len < len(yw) else 1
        sub_len = len(yw) // n_sub
        this: list[float] = []
        for s in range(n_sub):
            ys = yw[s * sub_len: (s + 1) * sub_len]
            ref = _refine_period(ys, coarse.lag)
            if ref is None:
                continue
            lag, se, clar = ref
            om = 2.0 * math.pi * fs_ / (blades * lag)
            this.append(om)
            sub_se.append(om * se / lag)
            clarities.append(clar)
        if not this:
            raise InputError(f"{rec.source}: {where}: the blade period could not be refined")
        sub_omegas.extend(this)
        win_omegas.append(float(np.mean(this)))

    omega = float(np.mean(win_omegas))
    n_sub_total = len(sub_omegas)
    spread = float(np.std(sub_omegas, ddof=1)) if n_sub_total > 1 else 0.0
    u_fit = math.sqrt(float(np.mean(np.square(sub_se))) / n_sub_total)
    # Floor: the method's own bias on synthetic recordings stays below 1e-4.
    unc = max(math.sqrt(spread**2 / n_sub_total + u_fit**2), 1e-4 * omega)
    clarity = float(np.mean(clarities))
    notes.append(
        f"{n_win} window(s) of {win / fs_:.3g} s from {start / fs_:.3g} s, "
        f"{n_sub_total} sub-window estimates"
    )

    # Quality checks on the result.
    if clarity < WEAK_CLARITY:
        warns.append(
            f"weak periodicity ({clarity:.2f} < {WEAK_CLARITY}): noisy recording, the speed may "
            "be unreliable; move the microphone closer to the blade tips"
        )
    if len(win_omegas) > 1:
        rel = (max(win_omegas) - min(win_omegas)) / omega
        if rel > 0.02:
            warns.append(f"speed changed by {100 * rel:.1f} % between windows: not steady")
    rpm = omega * 60.0 / (2.0 * math.pi)
    if rpm < rpm_lo * 1.02 or rpm > rpm_hi * 0.98:
        warns.append(
            f"{rpm:.0f} rpm is at the edge of the search range {rpm_lo:g}-{rpm_hi:g} rpm; "
            "widen rpm_range to check it is not a multiple of the true speed"
        )
    f_bp = blades * omega / (2.0 * math.pi)
    for f_n in notch_f:
        if abs(f_bp - f_n) < 1.0:
            warns.append(
                f"blade rate {f_bp:.2f} Hz is within 1 Hz of the mains hum at {f_n:.2f} Hz: "
                "part of its fundamental was removed with the hum (its harmonics carry the "
                "measurement)"
            )
            break
    return RotorSpeed(
        omega_rad_s=omega,
        uncertainty_rad_s=unc,
        blades=blades,
        window_omegas_rad_s=tuple(win_omegas),
        clarity=clarity,
        hum_hz=tuple(hums),
        warnings=tuple(warns),
        notes=tuple(notes),
        source=rec.source,
    )


def rotor_speed_from_wav(path: str | Path, blades: int = 2, **options: Any) -> RotorSpeed:
    """:func:`estimate_rotor_speed` of a WAV file (options as there)."""
    return estimate_rotor_speed(read_wav(path), blades=blades, **options)


def combine_repetitions(results: Sequence[RotorSpeed]) -> RotorSpeed:
    """Average repeated measurements at one PWM (the thesis: three repetitions).

    The mean of the repetitions' speeds; its uncertainty combines their scatter
    (standard error of the mean) with their own uncertainties.

    Raises
    ------
    InputError
        For no results or results with different blade counts.
    """
    if not results:
        raise InputError("results: at least one measurement is required")
    blades = {r.blades for r in results}
    if len(blades) != 1:
        raise InputError(f"results: blade counts differ ({sorted(blades)}); all must match")
    if len(results) == 1:
        return results[0]
    om = np.array([r.omega_rad_s for r in results])
    n = len(om)
    mean = float(om.mean())
    own = math.sqrt(float(np.sum([r.uncertainty_rad_s**2 for r in results]))) / n
    unc = math.sqrt(float(np.var(om, ddof=1)) / n + own**2)
    warns = [f"{r.source}: {w}" for r in results for w in r.warnings]
    rel = float(om.max() - om.min()) / mean
    if rel > 0.02:
        warns.append(f"repetitions differ by {100 * rel:.1f} %: the speed was not repeatable")
    return RotorSpeed(
        omega_rad_s=mean,
        uncertainty_rad_s=unc,
        blades=results[0].blades,
        window_omegas_rad_s=tuple(float(v) for v in om),
        clarity=float(np.mean([r.clarity for r in results])),
        hum_hz=tuple(sorted({h for r in results for h in r.hum_hz})),
        warnings=tuple(warns),
        notes=(f"mean of {n} repetitions",) + tuple(f"{r.source}: {m}" for r in results
                                                    for m in r.notes),
        source=", ".join(r.source for r in results),
    )
