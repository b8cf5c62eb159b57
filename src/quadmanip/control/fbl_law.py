"""The feedback-linearizing attitude torque law, written once (thesis Eqs. FBL_Ta1-FBL_Ta3,
FBLquadmanp_Ta1-Ta3).

``tau_a1 = I_x u_phi - theta_dot psi_dot (I_y - I_z) + I_r theta_dot Omega_bar``,
``tau_a2 = I_y u_theta - phi_dot psi_dot (I_z - I_x) - I_r phi_dot Omega_bar``,
``tau_a3 = I_z u_psi - phi_dot theta_dot (I_x - I_y)``.

Used by the rigs' attitude PID (:mod:`quadmanip.control.attitude`) as is, and by the
manipulator's FBL (:mod:`quadmanip.control.fbl`), which subtracts the arm's moment.
"""

from __future__ import annotations

from numba import njit

from ..params.layout import P_IR, P_IX, P_IY, P_IZ

__all__ = ["euler_torques"]


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def euler_torques(p, eta_dot, obar, u_phi, u_theta, u_psi):
    """Body torques ``(tau1, tau2, tau3)`` [N m] of Eqs. FBL_Ta1-FBL_Ta3.

    ``p`` the parameter vector (its inertias, nominal model), ``eta_dot`` (3,) the Euler
    rates, ``obar`` the rotors' ``Omega_bar`` [rad/s], ``u_*`` the commanded angular
    accelerations.
    """
    ix, iy, iz, ir = p[P_IX], p[P_IY], p[P_IZ], p[P_IR]
    pd, td, sd = eta_dot[0], eta_dot[1], eta_dot[2]
    tau1 = ix * u_phi - td * sd * (iy - iz) + ir * td * obar
    tau2 = iy * u_theta - pd * sd * (iz - ix) - ir * pd * obar
    tau3 = iz * u_psi - pd * td * (ix - iy)
    return tau1, tau2, tau3
