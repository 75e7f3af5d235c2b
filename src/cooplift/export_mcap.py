"""A trajectory as an MCAP file of ROS 2 messages (CDR), for Foxglove and ``ros2 bag``.

Topics, one message per output time each, stamped with the simulated time (from 0 s):

    /agent_<i>/pose            geometry_msgs/PoseStamped   position x_i, attitude R_i (world)
    /payload/pose              geometry_msgs/PoseStamped   x_c and, for a rigid payload, q_c
    /agent_<i>/contact_force   geometry_msgs/WrenchStamped contact force f_i on the payload
    /agent_<i>/thrust          geometry_msgs/WrenchStamped rotor force T_i R_i e3 (world axes)
    /tf                        tf2_msgs/TFMessage          world -> agent_<i>, world -> payload
    /agent_<i>/signals/<name>  std_msgs/Float64            the scalar signals (thrust, M_hat,
    /signals/<name>                                        V, ...) that are not all NaN

Frames: ``world`` (inertial, z up), ``agent_<i>`` and ``payload``. Written with the ``mcap``
and ``mcap-ros2-support`` packages; the message definitions are ROS 2's own text.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import signals as registry
from .atomic import atomic_path

_SEP = "=" * 80 + "\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TIME = "int32 sec\nuint32 nanosec\n"
_VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
_QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"


def _msgdef(main: str, *deps: tuple[str, str]) -> str:
    """A ROS 2 message definition with its dependencies appended (the ``ros2msg`` form
    that rosbag2 writes)."""
    return main + "".join(f"{_SEP}MSG: {name}\n{text}" for name, text in deps)


_DEPS = {
    "std_msgs/Header": _HEADER, "builtin_interfaces/Time": _TIME,
    "geometry_msgs/Point": _VECTOR3, "geometry_msgs/Vector3": _VECTOR3,
    "geometry_msgs/Quaternion": _QUATERNION,
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/Wrench": "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n",
    "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\n"
                               "geometry_msgs/Quaternion rotation\n",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\n"
                                      "geometry_msgs/Transform transform\n",
}


def _with(main, *names):
    return _msgdef(main, *((n, _DEPS[n]) for n in names))


MSGDEFS = {
    "geometry_msgs/msg/PoseStamped": _with(
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n", "std_msgs/Header",
        "builtin_interfaces/Time", "geometry_msgs/Pose", "geometry_msgs/Point",
        "geometry_msgs/Quaternion"),
    "geometry_msgs/msg/WrenchStamped": _with(
        "std_msgs/Header header\ngeometry_msgs/Wrench wrench\n", "std_msgs/Header",
        "builtin_interfaces/Time", "geometry_msgs/Wrench", "geometry_msgs/Vector3"),
    "tf2_msgs/msg/TFMessage": _with(
        "geometry_msgs/TransformStamped[] transforms\n", "geometry_msgs/TransformStamped",
        "std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Transform",
        "geometry_msgs/Vector3", "geometry_msgs/Quaternion"),
    "std_msgs/msg/Float64": "float64 data\n",
}


def quaternions(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w), ROS order, of rotation matrices R (..., 3, 3); NaN rows
    give NaN."""
    from scipy.spatial.transform import Rotation  # noqa: PLC0415

    flat = R.reshape(-1, 3, 3)
    out = np.full((flat.shape[0], 4), np.nan)
    ok = np.isfinite(flat).all(axis=(1, 2))
    if ok.any():
        out[ok] = Rotation.from_matrix(flat[ok]).as_quat()
    return out.reshape(R.shape[:-2] + (4,))


def _vec(v):
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q):
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def scalar_topics(traj) -> dict[str, np.ndarray]:
    """The scalar signals as {topic: values (K,)}, those that are NaN throughout left out."""
    out = {}
    for name, arr in traj.signals.items():
        if registry.info(name).size != 1 or name == "t_ref":
            continue
        if name in registry.AGENT_NAMES:
            for i in range(arr.shape[1]):
                if not np.isnan(arr[:, i]).all():
                    out[f"/agent_{i + 1}/signals/{name}"] = arr[:, i]
        elif not np.isnan(arr).all():
            out[f"/signals/{name}"] = arr
    return out


def write_mcap(traj, path) -> Path:
    """Write ``traj`` as MCAP (zstd chunks) to ``path``; see the module for the topics."""
    from mcap_ros2.writer import Writer  # noqa: PLC0415

    n = traj.n_agents
    x, f, F = traj["x"], traj["f"], traj["F"]
    q_agent = quaternions(traj["R"])
    x_c = traj["x_c"]
    q_c = traj.signals.get("q_c")
    if q_c is None or np.isnan(q_c).all():   # a point payload has no attitude: identity
        q_payload = np.tile([0.0, 0.0, 0.0, 1.0], (traj.t.size, 1))
    else:                                     # [q0, qv] -> (x, y, z, w)
        q_payload = np.concatenate([q_c[:, 1:], q_c[:, :1]], axis=1)
    scalars = scalar_topics(traj)
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        writer = Writer(fh)
        schema = {name: writer.register_msgdef(name, text) for name, text in MSGDEFS.items()}
        pose = schema["geometry_msgs/msg/PoseStamped"]
        wrench = schema["geometry_msgs/msg/WrenchStamped"]
        tf, scalar = schema["tf2_msgs/msg/TFMessage"], schema["std_msgs/msg/Float64"]
        writer.add_metadata("cooplift", {"scenario": traj.meta.get("scenario", {}).get(
            "name", "unnamed"), "units": "SI: m, s, N, rad; frames: world (z up), agent_<i>, "
            "payload"})
        for k, t in enumerate(traj.t):
            ns = int(round(float(t) * 1e9))
            header = {"stamp": _stamp(ns), "frame_id": "world"}

            def put(topic, sch, msg):
                writer.write_message(topic, sch, msg, log_time=ns, publish_time=ns,
                                     sequence=k)

            frames = [("payload", x_c[k], q_payload[k])]
            for i in range(n):
                a = f"agent_{i + 1}"
                frames.append((a, x[k, i], q_agent[k, i]))
                put(f"/{a}/pose", pose, {"header": header, "pose": {
                    "position": _vec(x[k, i]), "orientation": _quat(q_agent[k, i])}})
                put(f"/{a}/contact_force", wrench, {"header": header, "wrench": {
                    "force": _vec(f[k, i]), "torque": zero}})
                put(f"/{a}/thrust", wrench, {"header": header, "wrench": {
                    "force": _vec(F[k, i]), "torque": zero}})
            put("/payload/pose", pose, {"header": header, "pose": {
                "position": _vec(x_c[k]), "orientation": _quat(q_payload[k])}})
            put("/tf", tf, {"transforms": [
                {"header": header, "child_frame_id": child,
                 "transform": {"translation": _vec(p), "rotation": _quat(q)}}
                for child, p, q in frames]})
            for topic, values in scalars.items():
                put(topic, scalar, {"data": float(values[k])})
        writer.finish()
    return path
