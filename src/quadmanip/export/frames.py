"""Poses of the exported model's frames along a logged trajectory (vectorised).

The MCAP log, the animation and the browser viewer draw the same frames as the URDF:
``world -> body -> link0 -> link1 -> link2 -> end_effector`` (see :mod:`._tree`), so a
Foxglove user can load the exported URDF over the logged transforms.  The chain is the
DH chain of :mod:`quadmanip.kinematics` (Table D_H) written per frame; tests check the
end effector against :func:`quadmanip.kinematics.forward_kinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..params import SystemParams
from ..state import IPHI, IPSI, ITH1, ITH2, ITHETA, IX, IZ, NQ
from ._tree import BODY, END_EFFECTOR, LINK0, LINK1, LINK2, PAYLOAD, build_tree

#: Frames in chain order, each with its parent (``world`` first).
FRAME_CHAIN: tuple[tuple[str, str], ...] = (
    ("world", BODY), (BODY, LINK0), (LINK0, LINK1), (LINK1, LINK2), (LINK2, END_EFFECTOR))


@dataclass(frozen=True)
class FramePoses:
    """Parent-relative and world poses of :data:`FRAME_CHAIN` at ``n`` samples.

    ``local[name]`` and ``world[name]`` are (n, 4, 4) homogeneous transforms;
    ``rotors_world`` (n, 4, 3) are the rotor centres in the world frame.
    """

    local: dict[str, np.ndarray]
    world: dict[str, np.ndarray]
    rotors_world: np.ndarray


def _rz(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1] = c, -s, s, c
    R[..., 2, 2] = 1.0
    return R


def _rot_zyx(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    return _rz(psi) @ _ry(theta) @ _rx(phi)


def _ry(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 2, 0], R[..., 2, 2] = c, s, -s, c
    R[..., 1, 1] = 1.0
    return R


def _rx(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 1, 1], R[..., 1, 2], R[..., 2, 1], R[..., 2, 2] = c, -s, s, c
    R[..., 0, 0] = 1.0
    return R


def _hom(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def frame_poses(params: SystemParams, q: np.ndarray) -> FramePoses:
    """Poses of the model's frames at configurations ``q`` (n, 8) (:mod:`quadmanip.state`).

    Raises
    ------
    InputError
        If ``q`` is not an (n, 8) finite array.
    """
    qa = np.asarray(q, dtype=np.float64)
    if qa.ndim == 1:
        qa = qa[None, :]
    if qa.ndim != 2 or qa.shape[1] != NQ:
        raise InputError(f"q has shape {qa.shape}: must be (n, {NQ})")
    if not np.all(np.isfinite(qa)):
        raise InputError("q has non-finite entries")
    n = qa.shape[0]
    links = {lk.name: lk for lk in build_tree(params).links}
    local: dict[str, np.ndarray] = {}
    local[BODY] = _hom(_rot_zyx(qa[:, IPHI], qa[:, ITHETA], qa[:, IPSI]), qa[:, IX:IZ + 1])
    local[LINK0] = np.broadcast_to(_hom(links[LINK0].R, links[LINK0].xyz), (n, 4, 4)).copy()
    for name, idx in ((LINK1, ITH1), (LINK2, ITH2)):
        lk = links[name]
        local[name] = _hom(lk.R @ _rz(qa[:, idx]), np.broadcast_to(lk.xyz, (n, 3)))
    pl = links[PAYLOAD]
    local[END_EFFECTOR] = np.broadcast_to(_hom(pl.R, pl.xyz), (n, 4, 4)).copy()
    world: dict[str, np.ndarray] = {}
    for parent, child in FRAME_CHAIN:
        world[child] = local[child] if parent == "world" else world[parent] @ local[child]
    tree = build_tree(params)
    rotor_b = np.array([s.xyz for s in tree.sites[:4]])  # (4, 3) in {B}
    Tb = world[BODY]
    rotors = np.einsum("nij,kj->nki", Tb[:, :3, :3], rotor_b) + Tb[:, None, :3, 3]
    return FramePoses(local=local, world=world, rotors_world=rotors)


def quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(x, y, z, w)`` (..., 4) of rotation matrices (..., 3, 3), w >= 0."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # Shepperd: pick the largest of 4w^2, 4x^2, 4y^2, 4z^2 per sample (no loss near 180 deg)
    cands = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22,
                      1 - m00 - m11 + m22], axis=-1)
    k = np.argmax(cands, axis=-1)
    out = np.empty(R.shape[:-2] + (4,))
    r21, r12 = R[..., 2, 1], R[..., 1, 2]
    r02, r20 = R[..., 0, 2], R[..., 2, 0]
    r10, r01 = R[..., 1, 0], R[..., 0, 1]
    s = np.sqrt(np.maximum(np.take_along_axis(cands, k[..., None], -1)[..., 0], 1e-300)) * 2
    w = np.where(k == 0, 0.25 * s, np.where(k == 1, (r21 - r12) / s,
                 np.where(k == 2, (r02 - r20) / s, (r10 - r01) / s)))
    x = np.where(k == 0, (r21 - r12) / s, np.where(k == 1, 0.25 * s,
                 np.where(k == 2, (r01 + r10) / s, (r02 + r20) / s)))
    y = np.where(k == 0, (r02 - r20) / s, np.where(k == 1, (r01 + r10) / s,
                 np.where(k == 2, 0.25 * s, (r12 + r21) / s)))
    z = np.where(k == 0, (r10 - r01) / s, np.where(k == 1, (r02 + r20) / s,
                 np.where(k == 2, (r12 + r21) / s, 0.25 * s)))
    out[..., 0], out[..., 1], out[..., 2], out[..., 3] = x, y, z, w
    sign = np.where(out[..., 3] < 0, -1.0, 1.0)
    out *= sign[..., None]
    return out / np.linalg.norm(out, axis=-1, keepdims=True)
