"""ROS 2 bags in, without a ROS installation (issue 28): `sensor_msgs/PointCloud2`, or a depth
`sensor_msgs/Image` (16UC1 millimetres or 32FC1 metres) with its `sensor_msgs/CameraInfo` and an
optional colour image (rgb8, bgr8, rgba8, bgra8, mono8), read with the pure-Python ``rosbags``
library (``pip install 'graspxfer[ros]'``) from a bag folder or file (sqlite3 or MCAP).

>>> from graspxfer import bags                                          # doctest: +SKIP
>>> bags.topics("run1/")                                                # doctest: +SKIP
{'/camera/depth/image_rect_raw': 'sensor_msgs/msg/Image', ...}
>>> frame = bags.read_depth("run1/", "/camera/depth/image_rect_raw",   # doctest: +SKIP
...                         "/camera/depth/camera_info")

The message taken on a topic is the one whose header stamp is nearest to `stamp` (nanoseconds
since the epoch; the first one when None); the camera info and colour image are the ones nearest
to the depth image's stamp. A malformed message (data shorter than its size says, an unknown
encoding, a camera matrix that is not one) is a `graspxfer.FileFormatError` naming the bag, the
topic and what is wrong.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from ._core import FileFormatError
from ._deps import MissingDependencyError

__all__ = ["BagCloud", "BagDepth", "topics", "read_cloud", "read_depth", "pointcloud2_to_numpy"]

PathLike = Union[str, os.PathLike]


@dataclass
class BagCloud:
    """A point cloud from a bag: points (N, 3) in metres in `frame_id` (the camera), NaN rows for
    invalid points; colours (N, 3) uint8 or None; the organised size (width, height)."""

    points: np.ndarray
    colors: Optional[np.ndarray]
    width: int
    height: int
    frame_id: str
    stamp: int


@dataclass
class BagDepth:
    """A depth frame from a bag: depth (H, W) metres (0 = no depth), K (3, 3), rgb (H, W, 3) uint8
    or None, and the stamps (ns) of the depth image and of the camera info and colour image taken."""

    depth: np.ndarray
    K: np.ndarray
    rgb: Optional[np.ndarray]
    frame_id: str
    stamp: int
    info_stamp: int
    rgb_stamp: Optional[int]


def _rosbags():
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingDependencyError("reading ROS bags needs rosbags: pip install 'graspxfer[ros]'") from None
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE)


def _open(path: PathLike):
    AnyReader, store = _rosbags()
    p = Path(os.fsdecode(path))
    if not p.exists():
        raise FileFormatError(f"{p}: no such bag")
    try:
        reader = AnyReader([p], default_typestore=store)
        reader.open()
    except Exception as e:  # rosbags' own errors (not a bag, unreadable metadata)
        raise FileFormatError(f"{p}: cannot open the bag: {e}") from None
    return reader


def topics(path: PathLike) -> dict[str, str]:
    """Every topic of the bag and its message type."""
    reader = _open(path)
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def _stamp(msg: Any, fallback: int) -> int:
    h = getattr(msg, "header", None)
    if h is None:
        return fallback
    t = int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)
    return t if t > 0 else fallback


def _nearest(reader, path: Path, topic: str, want: str, stamp: Optional[int]):
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(f"{c.topic} ({c.msgtype})" for c in reader.connections) or "none"
        raise FileFormatError(f"{path}: no topic {topic!r} in the bag (topics: {have})")
    if conns[0].msgtype != want:
        raise FileFormatError(f"{path}: {topic} holds {conns[0].msgtype}, expected {want}")
    best, best_dt = None, None
    for conn, t, raw in reader.messages(connections=conns):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as e:
            raise FileFormatError(f"{path}: {topic}: a message does not deserialize as {want}: {e}") from None
        s = _stamp(msg, t)
        if stamp is None:
            return msg, s
        dt = abs(s - stamp)
        if best_dt is None or dt < best_dt:
            best, best_dt = (msg, s), dt
    if best is None:
        raise FileFormatError(f"{path}: {topic} has no message")
    return best


_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def _cloud_from_msg(msg: Any, where: str) -> tuple[np.ndarray, Optional[np.ndarray]]:
    w, h, step, row = int(msg.width), int(msg.height), int(msg.point_step), int(msg.row_step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if w * h == 0:
        return np.zeros((0, 3)), None
    if step <= 0 or row < w * step or data.size < (h - 1) * row + w * step:
        raise FileFormatError(
            f"{where}: {data.size} bytes of data for {w} x {h} points of {step} bytes (row_step {row})"
        )
    order = ">" if msg.is_bigendian else "<"
    fields = {}
    for f in msg.fields:
        t = _FIELD_TYPES.get(int(f.datatype))
        if t is None:
            raise FileFormatError(f"{where}: field {f.name!r} has an unknown datatype {f.datatype}")
        if int(f.offset) + np.dtype(t).itemsize > step:
            raise FileFormatError(f"{where}: field {f.name!r} at offset {f.offset} lies beyond point_step {step}")
        fields[f.name] = (order + t, int(f.offset))
    for a in "xyz":
        if a not in fields:
            raise FileFormatError(f"{where}: the cloud has no {a!r} field (fields: {', '.join(fields)})")
    rows = (
        np.lib.stride_tricks.as_strided(data, shape=(h, w * step), strides=(row, 1))
        if h > 1
        else data[: w * step].reshape(1, -1)
    )
    pts_bytes = np.ascontiguousarray(rows).reshape(h * w, step)

    def column(name):
        t, off = fields[name]
        size = np.dtype(t).itemsize
        return np.ascontiguousarray(pts_bytes[:, off : off + size]).view(t).reshape(-1)

    pts = np.stack([column(a).astype(np.float64) for a in "xyz"], axis=1)
    colors = None
    packed = "rgb" if "rgb" in fields else "rgba" if "rgba" in fields else None
    if packed and np.dtype(fields[packed][0]).itemsize == 4:
        t, off = fields[packed]
        v = np.ascontiguousarray(pts_bytes[:, off : off + 4]).view(order + "u4").reshape(-1)
        colors = np.stack([(v >> 16) & 0xFF, (v >> 8) & 0xFF, v & 0xFF], axis=1).astype(np.uint8)
    return pts, colors


def pointcloud2_to_numpy(msg: Any) -> tuple[np.ndarray, Optional[np.ndarray]]:
    """(points (N, 3) float64 with NaN rows kept, colours (N, 3) uint8 or None) of a
    `sensor_msgs/PointCloud2`: a message read from a bag, or one an rclpy node receives (the same
    fields), so a live node and a recorded bag decode alike (docs/ros2.md)."""
    missing = [
        a
        for a in ("width", "height", "point_step", "row_step", "data", "fields", "is_bigendian")
        if not hasattr(msg, a)
    ]
    if missing:
        raise TypeError(f"msg: expected a sensor_msgs/PointCloud2, got {type(msg).__name__} (no {', '.join(missing)})")
    return _cloud_from_msg(msg, "PointCloud2")


def read_cloud(path: PathLike, topic: str, stamp: Optional[int] = None) -> BagCloud:
    """The `sensor_msgs/PointCloud2` on `topic` nearest to `stamp` (first when None)."""
    p = Path(os.fsdecode(path))
    reader = _open(p)
    try:
        msg, s = _nearest(reader, p, topic, "sensor_msgs/msg/PointCloud2", stamp)
    finally:
        reader.close()
    pts, colors = _cloud_from_msg(msg, f"{p}: {topic}")
    return BagCloud(pts, colors, int(msg.width), int(msg.height), str(msg.header.frame_id), s)


def _image(msg: Any, where: str, kinds: dict) -> np.ndarray:
    enc = str(msg.encoding).lower()
    if enc not in kinds:
        raise FileFormatError(
            f"{where}: encoding {msg.encoding!r} is not read here (expected one of {', '.join(sorted(kinds))})"
        )
    dtype, channels = kinds[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    item = np.dtype(dtype).itemsize * channels
    data = np.asarray(msg.data, dtype=np.uint8)
    if h * w == 0 or step < w * item or data.size < (h - 1) * step + w * item:
        raise FileFormatError(f"{where}: {data.size} bytes for a {w} x {h} {msg.encoding} image (step {step})")
    rows = np.stack([data[r * step : r * step + w * item] for r in range(h)])
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    a = rows.reshape(-1).view(dt).reshape(h, w, channels) if channels > 1 else rows.reshape(-1).view(dt).reshape(h, w)
    return a.astype(np.dtype(dtype).newbyteorder("="))


_DEPTH = {"16uc1": ("u2", 1), "mono16": ("u2", 1), "32fc1": ("f4", 1)}
_COLOUR = {"rgb8": ("u1", 3), "bgr8": ("u1", 3), "rgba8": ("u1", 4), "bgra8": ("u1", 4), "mono8": ("u1", 1)}


def read_depth(
    path: PathLike,
    depth_topic: str,
    info_topic: str,
    rgb_topic: Optional[str] = None,
    stamp: Optional[int] = None,
    depth_scale: Optional[float] = None,
) -> BagDepth:
    """A depth frame: the depth image on `depth_topic` nearest to `stamp`, the camera info and the
    colour image nearest to it. 16UC1 is millimetres unless `depth_scale` (metres per unit) says
    otherwise; 32FC1 is metres (NaN / 0 = no depth)."""
    from .io import _as_K, _depth_metres

    p = Path(os.fsdecode(path))
    reader = _open(p)
    try:
        dmsg, ds = _nearest(reader, p, depth_topic, "sensor_msgs/msg/Image", stamp)
        imsg, is_ = _nearest(reader, p, info_topic, "sensor_msgs/msg/CameraInfo", ds)
        cmsg, cs = _nearest(reader, p, rgb_topic, "sensor_msgs/msg/Image", ds) if rgb_topic else (None, None)
    finally:
        reader.close()
    raw = _image(dmsg, f"{p}: {depth_topic}", _DEPTH)
    depth = _depth_metres(raw, p, depth_scale)
    K = _as_K(np.asarray(imsg.k, dtype=np.float64), f"{p}: {info_topic}: k")
    if (int(imsg.width), int(imsg.height)) not in ((0, 0), (depth.shape[1], depth.shape[0])):
        raise FileFormatError(
            f"{p}: {info_topic} is for a {imsg.width} x {imsg.height} image, the depth image is "
            f"{depth.shape[1]} x {depth.shape[0]}"
        )
    rgb = None
    if cmsg is not None:
        c = _image(cmsg, f"{p}: {rgb_topic}", _COLOUR)
        enc = str(cmsg.encoding).lower()
        if c.ndim == 2:
            c = np.repeat(c[..., None], 3, axis=2)
        c = c[..., :3]
        if enc.startswith("bgr"):
            c = c[..., ::-1]
        if c.shape[:2] != depth.shape:
            raise FileFormatError(
                f"{p}: {rgb_topic} is {c.shape[1]} x {c.shape[0]}, the depth image is "
                f"{depth.shape[1]} x {depth.shape[0]} (register the colour to the depth first)"
            )
        rgb = np.ascontiguousarray(c, dtype=np.uint8)
    return BagDepth(depth, K, rgb, str(dmsg.header.frame_id), ds, is_, cs)
