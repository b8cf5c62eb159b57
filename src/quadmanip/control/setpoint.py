"""Set-point controller kind: thrust, attitude and joint set-points from outside,
through inner loops (the gym environments' ``action="attitude"``, :mod:`quadmanip.gym`).

* body torques: the rigs' attitude FBL PID
  (:func:`quadmanip.control.attitude.attitude_fbl_step`, Eqs. FBL_Ta1-FBL_uep, Table
  PIDparquad gains of :class:`~quadmanip.control.attitude.AttitudeGains`) towards the
  held ``phi_d, theta_d, psi_d`` (zero rates and accelerations);
* joint torques: the manipulator FBL's joint law ``T_m = M_arm u - N_arm`` (Eqs.
  FBLquadmanp_Tm1-Tm2, :func:`quadmanip.dynamics.arm_joint_terms`, body accelerations
  taken as zero) with ``u = Kp e - Kd theta_dot``, ``(Kp, Kd)`` the theta1/theta2 rows
  of :class:`~quadmanip.control.fbl.FBLGains` (Table FBL parameters; no integral);
* thrust: the held collective thrust.

``cparams = [set-points (SP_SIZE), joint gains (4), attitude cparams (AT_NPARAM)]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..dynamics._kernels import arm_joint_terms_kernel
from ..params import SystemParams
from ..signals import M_Q, M_V, REF_ATT, REF_ATT_ACC, REF_SIZE, chain
from ..state import ITH1, ITH2, UJ1, UJ2, UT
from .attitude import AT_NPARAM, AT_NSTATE, AttitudeGains, attitude_fbl_step
from .base import CompiledController
from .fbl import FBLGains

__all__ = ["SETPOINT", "SetpointController", "setpoint_step"]

#: The held set-points (what the gym's attitude action writes).
SETPOINT = chain("set-point", [("thrust", 1), ("att", 3), ("joints", 2)])
SP_THRUST = SETPOINT.offset("thrust")
SP_ATT = SETPOINT.offset("att")
SP_JOINTS = SETPOINT.offset("joints")
SP_SIZE = SETPOINT.size
_KJ = SP_SIZE  # Kp1, Kd1, Kp2, Kd2
_AT = _KJ + 4


@njit(cache=True, error_model="numpy", _nrt=True)
def setpoint_step(cp, cs, p, t, meas, ref, cmd):
    """One sample towards the held set-points ``cp[:SP_SIZE]`` (module docstring)."""
    r = np.zeros(REF_SIZE)
    for i in range(3):
        r[REF_ATT + i] = cp[SP_ATT + i]
        r[REF_ATT_ACC + i] = 0.0
    attitude_fbl_step(cp[_AT:], cs, p, t, meas, r, cmd)
    q = meas[M_Q:M_Q + 8]
    v = meas[M_V:M_V + 8]
    M_arm = np.empty((2, 2))
    N_arm = np.empty(2)
    arm_joint_terms_kernel(p, q, v, np.zeros(6), 0.0, M_arm, N_arm)
    u1 = cp[_KJ] * (cp[SP_JOINTS] - q[ITH1]) - cp[_KJ + 1] * v[ITH1]
    u2 = cp[_KJ + 2] * (cp[SP_JOINTS + 1] - q[ITH2]) - cp[_KJ + 3] * v[ITH2]
    cmd[UT] = cp[SP_THRUST]
    cmd[UJ1] = M_arm[0, 0] * u1 + M_arm[0, 1] * u2 - N_arm[0]
    cmd[UJ2] = M_arm[1, 0] * u1 + M_arm[1, 1] * u2 - N_arm[1]


class SetpointController(CompiledController):
    """Thrust, attitude and joint set-points through inner loops (module docstring).

    Parameters
    ----------
    params : SystemParams
        Nominal model.
    dt : float
        Sample period [s].
    """

    name = "setpoint"
    kernel = staticmethod(setpoint_step)
    gains_type = None
    plant = "any"

    def __init__(self, params: SystemParams, dt: float = 1.8e-3) -> None:
        super().__init__(params, dt)
        fb = FBLGains()
        at = AttitudeGains().to_array(self.dt, 0.0)
        assert at.size == AT_NPARAM
        self.cparams = np.concatenate([np.zeros(SP_SIZE),
                                       [fb.theta1[0], fb.theta1[1], fb.theta2[0], fb.theta2[1]],
                                       at])
        self.cstate = np.zeros(AT_NSTATE)

    def set_setpoint(self, sp: np.ndarray) -> None:
        """Hold ``sp`` (SP_SIZE,: thrust [N], phi_d, theta_d, psi_d, theta1_d, theta2_d
        [rad]) from the next sample."""
        self.cparams[:SP_SIZE] = sp

    def reset(self) -> None:
        """Zero the attitude integrals."""
        self.cstate[:] = 0.0
