"""Model export: the system as URDF (Pinocchio, ROS, Drake, Isaac) and MJCF (MuJoCo).

>>> from quadmanip.params import thesis
>>> from quadmanip.export import export_mjcf, export_urdf, validate_urdf
>>> xml = export_mjcf(thesis(), payload_mass=0.15)
>>> validate_urdf(export_urdf(thesis()))
[]

Both files are written from one tree (:func:`build_tree`): the thesis's masses,
slender-rod inertias (Eq. Iii), DH frames (Table D_H), joint limits and friction, the
payload as a separate body (``payload``, default mass 0), rotor frames and, in the
MJCF, force/torque motors (``thrust``, ``tau1``-``tau3``, ``tau_j1``, ``tau_j2``).
Coordinates and the Pinocchio mapping: :mod:`quadmanip.export.mjcf`,
:mod:`quadmanip.export.urdf` and docs/model-export.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from .._atomic import write_text_atomic
from ..errors import InputError
from ..params import SystemParams
from ._tree import (
    END_EFFECTOR,
    JOINT1,
    JOINT2,
    PAYLOAD,
    ROOT_JOINT,
    ROTOR_NAMES,
    ModelTree,
    build_tree,
)
from .mjcf import ACTUATOR_NAMES, PAYLOAD_BODY, ROD_AXIAL_INERTIA, export_mjcf
from .urdf import UrdfProblem, export_urdf, validate_urdf

__all__ = [
    "ACTUATOR_NAMES",
    "END_EFFECTOR",
    "FORMATS",
    "JOINT1",
    "JOINT2",
    "PAYLOAD",
    "PAYLOAD_BODY",
    "ROD_AXIAL_INERTIA",
    "ROOT_JOINT",
    "ROTOR_NAMES",
    "ModelTree",
    "UrdfProblem",
    "build_tree",
    "export_mjcf",
    "export_model",
    "export_urdf",
    "validate_urdf",
    "write_model",
]

ModelFormat = Literal["urdf", "mjcf"]
#: Formats of :func:`export_model`.
FORMATS: tuple[str, ...] = ("urdf", "mjcf")


def export_model(params: SystemParams, fmt: str, payload_mass: float = 0.0) -> str:
    """The model as ``fmt`` (``"urdf"`` or ``"mjcf"``) text.

    Raises
    ------
    InputError
        Unknown format or a bad payload mass.
    """
    if fmt == "urdf":
        return export_urdf(params, payload_mass)
    if fmt == "mjcf":
        return export_mjcf(params, payload_mass)
    raise InputError(f"format = {fmt!r}: allowed values are {', '.join(FORMATS)}")


def write_model(path: str | Path, params: SystemParams, fmt: str,
                payload_mass: float = 0.0) -> Path:
    """Write :func:`export_model` to ``path`` atomically (temp file beside, then rename)."""
    return write_text_atomic(path, export_model(params, fmt, payload_mass))
