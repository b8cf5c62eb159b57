"""MCAP logs with Foxglove's well-known schemas (Protobuf), for Foxglove and PlotJuggler.

Channels (every one carries exactly one message per logged sample, log time = the
sample's simulated time in nanoseconds):

* ``/tf/body``, ``/tf/link0``, ``/tf/link1``, ``/tf/link2``, ``/tf/end_effector``:
  ``foxglove.FrameTransform``, the chain ``world -> body -> link0 -> link1 -> link2 ->
  end_effector`` of the exported URDF (:mod:`quadmanip.export.frames`), so the URDF
  attached to the file (``quadmanip.urdf``) can be drawn over them;
* ``/scene``: ``foxglove.SceneUpdate``: the vehicle (body box, four rotor discs, links),
  the targets (:meth:`RunLog.targets`), the end-effector reference, the payload while
  carried and the pick/place markers;
* ``/state``, ``/reference``, ``/end_effector``, ``/command``, ``/estimate``, ``/other``:
  plottable ``quadmanip.<Group>`` messages, one double field per log column
  (:data:`SIGNAL_GROUPS`), present when the run has those columns (``/estimate`` and the
  velocities only from a run still in memory: ``timeseries.csv`` does not keep them).

Metadata record ``quadmanip``: run name, parameters, events.  Compression: zstd chunks.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path
from ..errors import InputError
from ..export import export_urdf
from ..export._tree import BODY, END_EFFECTOR, LINK0, LINK1, LINK2
from ..export.frames import FRAME_CHAIN, frame_poses, quat_xyzw
from ..sim.columns import CSV_COLUMNS, EE_NAMES, EST_NAMES, EXTRA_COLUMNS
from ..state import Q_NAMES, V_NAMES
from .run import EE_REF_NAMES, RunLog

#: Plottable groups: channel ``/<group>``, message ``quadmanip.<Group>``, the columns in
#: each (taken when present); ``other`` gets every remaining numeric column.
SIGNAL_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("state", Q_NAMES + V_NAMES),
    ("reference", tuple(f"{n}_d" for n in Q_NAMES) + EE_REF_NAMES),
    ("end_effector", EE_NAMES + ("ee_pos_err", "ee_rot_err")),
    ("command", CSV_COLUMNS[CSV_COLUMNS.index("u1"):]
     + tuple(c for c in EXTRA_COLUMNS if c.endswith("_cmd") or c.startswith(("sat_", "omega")))),
    ("estimate", EST_NAMES),
)
#: Transform channels, in chain order.
TF_TOPICS: tuple[str, ...] = tuple(f"/tf/{child}" for _, child in FRAME_CHAIN)
SCENE_TOPIC = "/scene"


def _mcap_modules() -> Any:
    try:
        from foxglove_schemas_protobuf.Color_pb2 import Color
        from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
        from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
        from foxglove_schemas_protobuf.Pose_pb2 import Pose
        from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
        from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
        from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
        from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
        from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
        from mcap.writer import CompressionType
        from mcap_protobuf.writer import Writer
    except ImportError:
        raise InputError("MCAP export needs mcap, mcap-protobuf-support and "
                         "foxglove-schemas-protobuf: pip install 'quadmanip[viz]'") from None
    return dict(Color=Color, CubePrimitive=CubePrimitive, CylinderPrimitive=CylinderPrimitive,
                FrameTransform=FrameTransform, Pose=Pose, Quaternion=Quaternion,
                SceneEntity=SceneEntity, SceneUpdate=SceneUpdate,
                SpherePrimitive=SpherePrimitive, TextPrimitive=TextPrimitive, Vector3=Vector3,
                descriptor_pb2=descriptor_pb2, descriptor_pool=descriptor_pool,
                message_factory=message_factory, CompressionType=CompressionType, Writer=Writer)


def signal_groups(columns: dict[str, np.ndarray]) -> list[tuple[str, tuple[str, ...]]]:
    """The :data:`SIGNAL_GROUPS` present in ``columns`` plus ``other`` (the rest, not ``t``)."""
    out = []
    used = {"t"}
    for group, names in SIGNAL_GROUPS:
        present = tuple(n for n in names if n in columns and n not in used)
        used.update(present)
        if present:
            out.append((group, present))
    rest = tuple(n for n in columns if n not in used)
    if rest:
        out.append(("other", rest))
    return out


def _message_classes(m: Any, groups: list[tuple[str, tuple[str, ...]]]) -> dict[str, Any]:
    """Protobuf classes ``quadmanip.<Group>`` with ``t`` and one double per column."""
    d = m["descriptor_pb2"]
    fdp = d.FileDescriptorProto(name="quadmanip/signals.proto", package="quadmanip",
                                syntax="proto3")
    for group, names in groups:
        msg = fdp.message_type.add(name=_type_name(group))
        for k, col in enumerate(("t",) + names, start=1):
            msg.field.add(name=col, number=k, type=d.FieldDescriptorProto.TYPE_DOUBLE,
                          label=d.FieldDescriptorProto.LABEL_OPTIONAL)
    pool = m["descriptor_pool"].DescriptorPool()
    fd = pool.Add(fdp)
    del fd
    return {g: m["message_factory"].GetMessageClass(
        pool.FindMessageTypeByName(f"quadmanip.{_type_name(g)}")) for g, _ in groups}


def _type_name(group: str) -> str:
    return "".join(part.capitalize() for part in group.split("_"))


@dataclass(frozen=True)
class McapInfo:
    """What :func:`write_mcap` wrote: path, channels (topic -> schema name), messages."""

    path: Path
    channels: dict[str, str]
    messages_per_channel: int


def _ns(t: float) -> int:
    return int(round(t * 1e9))


def _scene_builder(m: Any, run: RunLog) -> Callable[[int, int], Any]:
    """A function (sample index, log time ns) -> foxglove.SceneUpdate."""
    p = run.params
    a, b = p.arm, p.body
    Color, Pose, Quat, V3 = m["Color"], m["Pose"], m["Quaternion"], m["Vector3"]
    grey, blue = Color(r=0.3, g=0.3, b=0.3, a=1.0), Color(r=0.2, g=0.35, b=0.85, a=1.0)
    orange, green = Color(r=0.9, g=0.5, b=0.1, a=1.0), Color(r=0.1, g=0.7, b=0.2, a=1.0)
    red = Color(r=0.85, g=0.1, b=0.1, a=0.8)
    ident = Quat(x=0.0, y=0.0, z=0.0, w=1.0)
    # a rod along +x of its frame (cylinders are along z: rotate +90 deg about y)
    along_x = Quat(x=0.0, y=math.sqrt(0.5), z=0.0, w=math.sqrt(0.5))
    rotor_xyz = ((b.d, 0, 0), (0, -b.d, 0), (-b.d, 0, 0), (0, b.d, 0))
    targets = run.targets()
    t = run.t
    ev_pos = {}
    q = run.q()
    for ev in run.events:
        k = run.index_at(ev.t)
        ev_pos[ev.kind + f"@{ev.t:g}"] = frame_poses(p, q[k])  # EE where it happened
    ref_ok = run.has(*EE_REF_NAMES[:3])
    carried = run.columns.get("payload_mass")

    def entity(ts: Any, frame: str, eid: str, **prims: Any) -> Any:
        return m["SceneEntity"](timestamp=ts, frame_id=frame, id=eid, frame_locked=True,
                                **prims)

    def build(k: int, ns: int) -> Any:
        from google.protobuf.timestamp_pb2 import Timestamp

        ts = Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)
        ents = [
            entity(ts, BODY, "body", cubes=[m["CubePrimitive"](
                pose=Pose(position=V3(x=0, y=0, z=0), orientation=ident),
                size=V3(x=0.1, y=0.1, z=0.04), color=blue)],
                cylinders=[m["CylinderPrimitive"](
                    pose=Pose(position=V3(x=x, y=y, z=z + 0.02), orientation=ident),
                    size=V3(x=0.8 * b.d, y=0.8 * b.d, z=0.005), bottom_scale=1, top_scale=1,
                    color=grey) for x, y, z in rotor_xyz]),
            entity(ts, LINK0, "link0", cylinders=[m["CylinderPrimitive"](
                pose=Pose(position=V3(x=0, y=0, z=-a.L0 / 2), orientation=ident),
                size=V3(x=0.012, y=0.012, z=a.L0), bottom_scale=1, top_scale=1, color=orange)]),
        ]
        for name, length in ((LINK1, a.L1), (LINK2, a.L2)):
            ents.append(entity(ts, name, name, cylinders=[m["CylinderPrimitive"](
                pose=Pose(position=V3(x=length / 2, y=0, z=0), orientation=along_x),
                size=V3(x=0.012, y=0.012, z=length), bottom_scale=1, top_scale=1,
                color=orange)]))
        if carried is not None and carried[k] > 0:
            ents.append(entity(ts, END_EFFECTOR, "payload", spheres=[m["SpherePrimitive"](
                pose=Pose(position=V3(x=0, y=0, z=0), orientation=ident),
                size=V3(x=0.04, y=0.04, z=0.04), color=green)]))
        if ref_ok:
            c = run.columns
            ents.append(entity(ts, "world", "ee_reference", spheres=[m["SpherePrimitive"](
                pose=Pose(position=V3(x=c["x_ee_d"][k], y=c["y_ee_d"][k], z=c["z_ee_d"][k]),
                          orientation=ident), size=V3(x=0.03, y=0.03, z=0.03), color=red)]))
        if len(targets):
            ents.append(entity(ts, "world", "targets", cubes=[m["CubePrimitive"](
                pose=Pose(position=V3(x=tg[0], y=tg[1], z=tg[2]), orientation=ident),
                size=V3(x=0.05, y=0.05, z=0.05), color=Color(r=0.9, g=0.8, b=0.1, a=0.6))
                for tg in targets]))
        marks = []
        for label, fp in ev_pos.items():
            if t[k] >= float(label.split("@")[1]):
                pos = fp.world[END_EFFECTOR][0, :3, 3]
                marks.append(m["TextPrimitive"](
                    pose=Pose(position=V3(x=pos[0], y=pos[1], z=pos[2] + 0.1),
                              orientation=ident), billboard=True, font_size=14,
                    scale_invariant=True, color=Color(r=0, g=0, b=0, a=1),
                    text=label.split("@")[0]))
        if marks:
            ents.append(entity(ts, "world", "events", texts=marks))
        return m["SceneUpdate"](entities=ents)

    return build


def iter_transforms(run: RunLog) -> Iterator[tuple[int, str, str, np.ndarray, np.ndarray]]:
    """``(sample, parent, child, translation (3,), quaternion xyzw (4,))`` per frame and
    sample, in chain order (what the ``/tf/*`` channels hold)."""
    fp = frame_poses(run.params, run.q())
    quats = {c: quat_xyzw(fp.local[c][:, :3, :3]) for _, c in FRAME_CHAIN}
    for k in range(run.n):
        for parent, child in FRAME_CHAIN:
            yield k, parent, child, fp.local[child][k, :3, 3], quats[child][k]


def write_mcap(path: str | Path, run: RunLog) -> McapInfo:
    """Write ``run`` as an MCAP file (see the module docstring), atomically.

    Raises
    ------
    InputError
        The MCAP packages are missing (names the extra) or the run is empty.
    """
    m = _mcap_modules()
    if run.n == 0:
        raise InputError(f"run {run.name!r} has no samples")
    groups = signal_groups(run.columns)
    classes = _message_classes(m, groups)
    scene = _scene_builder(m, run)
    FT, V3, Quat = m["FrameTransform"], m["Vector3"], m["Quaternion"]
    from google.protobuf.timestamp_pb2 import Timestamp

    t = run.t
    cols = {g: [run.columns[c] for c in names] for g, names in groups}
    target = Path(path)
    channels: dict[str, str] = {}
    with atomic_path(target) as tmp:
        with tmp.open("wb") as fh:
            writer = m["Writer"](fh, compression=m["CompressionType"].ZSTD)
            meta = {"run": run.name, "params": run.params.name,
                    "params_source": run.params_source,
                    "events": json.dumps([e.__dict__ for e in run.events]),
                    "targets": json.dumps(run.targets().tolist()),
                    "samples": str(run.n)}
            writer.add_metadata("quadmanip", meta)
            urdf = export_urdf(run.params).encode()
            writer.add_attachment(0, _ns(float(t[0])), "quadmanip.urdf",
                                  "application/xml", urdf)
            for k, parent, child, xyz, qu in iter_transforms(run):
                ns = _ns(float(t[k]))
                ts = Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)
                msg = FT(timestamp=ts, parent_frame_id=parent, child_frame_id=child,
                         translation=V3(x=xyz[0], y=xyz[1], z=xyz[2]),
                         rotation=Quat(x=qu[0], y=qu[1], z=qu[2], w=qu[3]))
                writer.write_message(f"/tf/{child}", msg, log_time=ns, publish_time=ns)
                if child == FRAME_CHAIN[-1][1]:
                    writer.write_message(SCENE_TOPIC, scene(k, ns), log_time=ns,
                                         publish_time=ns)
                    tk = float(t[k])
                    for g, names in groups:
                        vals = {c: float(col[k]) for c, col in zip(names, cols[g], strict=True)}
                        writer.write_message(f"/{g}", classes[g](t=tk, **vals), log_time=ns,
                                             publish_time=ns)
            writer.finish()
    channels.update({topic: "foxglove.FrameTransform" for topic in TF_TOPICS})
    channels[SCENE_TOPIC] = "foxglove.SceneUpdate"
    channels.update({f"/{g}": f"quadmanip.{_type_name(g)}" for g, _ in groups})
    return McapInfo(path=target, channels=channels, messages_per_channel=run.n)
