"""The rotation helpers of the estimation stage: :mod:`quadmanip.rotations` (written once
for every stage), re-exported under the names the estimation code and its users know."""

from __future__ import annotations

from ..rotations import *  # noqa: F403
from ..rotations import __all__  # noqa: F401
