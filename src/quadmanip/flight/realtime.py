"""The real-time loop's scheduling hint: a short EEVDF slice (Linux >= 6.12), no privilege.

On a shared machine the flight loop is woken every period (and the virtual board on
every request), runs ~0.2 ms and sleeps again.  Linux's fair scheduler (EEVDF since
6.6) orders runnable tasks by a virtual deadline ``eligible time + slice``; with the
default 3 ms slice a task waking beside CPU-bound jobs can wait for their slices
before it runs, longer than the 1.8 ms period.  ``sched_setattr`` with
``sched_runtime`` set asks for a shorter slice for an ordinary (``SCHED_OTHER``)
task (kernel 6.12 "custom slice"): earlier deadlines, so the short bursts run sooner
after waking, and no more CPU share (fairness and ``nice`` are unchanged; no
capability is needed, unlike SCHED_FIFO or a negative nice, which are not used).

The hint is per thread: :func:`request_short_slice` applies to the calling thread (the
flight loop, the virtual devices' serving threads, the step plant's thread).  It never
raises; elsewhere (other systems, older kernels, a seccomp filter) it does nothing and
returns False.  ``QUADMANIP_RT_SLICE=0`` in the environment turns it off (to compare).

Measured (``quadmanip hil thesis_dcm --duration 20 --controller fmrlc``, 2-core AMD
EPYC VM, Linux 7.3, flight software in its own process; one run each): quiet machine
0.26 % late cycles with the hint, 0.19 % without (both noise); beside two CPU-bound
processes (load ~2.7) 2.94 % with it, 3.89 % without.
"""

from __future__ import annotations

import ctypes
import os
import platform
import struct
import sys

__all__ = ["request_short_slice"]

#: sched_setattr's syscall number by machine (Linux); absent: not attempted
_SYS_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274, "arm64": 274}
#: EEVDF clamps a custom slice to [0.1, 100] ms
_SLICE_MIN_S, _SLICE_MAX_S = 1e-4, 0.1


def request_short_slice(slice_s: float = 2e-4) -> bool:
    """Ask the kernel for a ``slice_s`` EEVDF slice for the calling thread.

    Keeps the thread's policy (``SCHED_OTHER``) and nice value.  Returns True when the
    kernel accepted it.
    """
    nr = _SYS_SCHED_SETATTR.get(platform.machine())
    if (not sys.platform.startswith("linux") or nr is None
            or os.environ.get("QUADMANIP_RT_SLICE", "1") == "0"):
        return False
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            return False
        nice = os.getpriority(os.PRIO_PROCESS, 0)
        runtime_ns = int(min(max(slice_s, _SLICE_MIN_S), _SLICE_MAX_S) * 1e9)
        # struct sched_attr (SCHED_ATTR_SIZE_VER0, 48 bytes): size, policy, flags, nice,
        # priority, runtime, deadline, period
        attr = struct.pack("=IIQiIQQQ", 48, os.SCHED_OTHER, 0, nice, 0, runtime_ns, 0, 0)
        buf = ctypes.create_string_buffer(attr, len(attr))
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.syscall(nr, 0, buf, 0) == 0
    except (OSError, AttributeError, ValueError):
        return False
