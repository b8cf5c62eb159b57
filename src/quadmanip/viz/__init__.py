"""See a flight: headless 3-D animation (:mod:`.animate`) and a browser viewer (:mod:`.viewer`).

Both draw the exported model's frames (:mod:`quadmanip.export.frames`) from a
:class:`quadmanip.logs.RunLog`; they need the ``[viz]`` extra (imageio, imageio-ffmpeg,
viser).  See docs/visualisation.md.
"""

from __future__ import annotations

from .animate import (
    BODY_RGB,
    AnimationInfo,
    AnimationOptions,
    Animator,
    animate_run,
    frame_times,
    render_frame,
    require_video,
)

__all__ = [
    "BODY_RGB",
    "AnimationInfo",
    "AnimationOptions",
    "Animator",
    "animate_run",
    "frame_times",
    "render_frame",
    "require_video",
]
