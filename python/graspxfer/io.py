"""Point cloud files (PCD ascii/binary/binary_compressed, PLY ascii/binary), meshes (PLY, OBJ) and
depth images (16-bit PNG, .npy, .npz) with camera intrinsics (JSON, YAML).

Every reader validates the file before PCL parses it: a missing, empty, malformed or truncated
file raises graspxfer.FileFormatError naming the file and what is wrong.

>>> import graspxfer
>>> scene = graspxfer.io.read_cloud_data("scene.pcd", keep_invalid=True)   # doctest: +SKIP
>>> scene.points.shape, scene.width, scene.height, scene.labels            # doctest: +SKIP
>>> mesh = graspxfer.io.read_mesh("mug_mm.ply", scale=0.001)                # doctest: +SKIP
>>> points, normals = graspxfer.io.sample_surface(mesh, 2000, seed=1, return_normals=True)  # doctest: +SKIP
>>> cloud = graspxfer.io.read_depth_cloud("depth.png", "intrinsics.yaml")   # doctest: +SKIP
>>> cloud.width, cloud.height, cloud.points.shape     # organised; NaN rows without depth  # doctest: +SKIP
"""

from __future__ import annotations

from ._core import io as _core_io
from ._core.io import *  # noqa: F403
from ._core.io import CloudData, Intrinsics, Mesh, cloud_from_depth, read_intrinsics, read_mesh, sample_surface

# The binding's names, then the Python-level readers and writers below.
__all__ = _core_io.__all__ + [
    "DepthFrame",
    "default_mesh_scale",
    "mesh_cloud",
    "mesh_signed_volume",
    "read_camera_matrix",
    "read_depth",
    "read_depth_cloud",
    "read_depth_frame",
    "read_rgb",
    "stable_pose",
    "write_depth_png",
]


# ----------------------------------------------------------------------------------------------
# Depth images (RGB-D cameras)

import io as _stdio
import os as _os
import pickle as _pickle
from dataclasses import dataclass as _dataclass
from pathlib import Path as _Path
from typing import Any as _Any
from typing import Optional as _Optional

import numpy as _np

from . import _png
from ._core import FileFormatError as _FileFormatError

# Largest depth/colour/container file read (a 4K float64 depth image is 66 MB).
MAX_IMAGE_FILE_BYTES = 1 << 30
_DEPTH_KEYS = ("depth", "depth_m", "depth_image")
_K_KEYS = ("K", "intrinsics_matrix", "camera_matrix", "intrinsics")
_RGB_KEYS = ("rgb", "image", "color", "colour")


@_dataclass
class DepthFrame:
    """One RGB-D frame: depth in metres (H, W) float64 (NaN/0 = no return), the camera matrix K
    (None when the file does not hold one), the aligned colour image (H, W, 3) uint8 or None."""

    depth: _np.ndarray
    K: _Optional[_np.ndarray] = None
    rgb: _Optional[_np.ndarray] = None
    source: str = ""


class _NumpyOnlyUnpickler(_pickle.Unpickler):
    """Unpickles numpy arrays, dicts, lists and strings only: a pickled frame file cannot run code."""

    _ALLOWED = {
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core._multiarray_umath", "_reconstruct"),
        ("numpy._core._multiarray_umath", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
    }

    def find_class(self, module: str, name: str) -> _Any:
        if (module, name) not in self._ALLOWED:
            raise _pickle.UnpicklingError(f"refusing to load {module}.{name} (only numpy arrays are read)")
        if name == "_reconstruct":
            try:
                from numpy._core.multiarray import _reconstruct
            except ImportError:  # numpy < 2
                from numpy.core.multiarray import _reconstruct  # type: ignore

            def empty_then_set(cls, shape, typecode):
                # numpy pickles an array as an empty (0,) array whose state (shape, dtype, the data
                # itself) follows; any other shape would allocate memory no byte of the file fills.
                if cls is not _np.ndarray or tuple(shape) != (0,):
                    raise _pickle.UnpicklingError(
                        f"refusing an array reconstructed as {getattr(cls, '__name__', cls)}"
                        f" of shape {shape!r} (numpy writes (0,) and then its data)"
                    )
                return _reconstruct(cls, shape, typecode)

            return empty_then_set
        if name == "scalar":
            try:
                from numpy._core.multiarray import scalar
            except ImportError:
                from numpy.core.multiarray import scalar  # type: ignore
            return scalar
        return getattr(_np, name)


def _file_bytes(path: _Path) -> bytes:
    try:
        st = path.stat()
    except OSError as e:
        raise _FileFormatError(f"{path}: cannot read ({e.strerror or e})") from None
    if not path.is_file():
        raise _FileFormatError(f"{path}: not a regular file")
    if st.st_size > MAX_IMAGE_FILE_BYTES:
        raise _FileFormatError(f"{path}: {st.st_size} bytes is larger than the {MAX_IMAGE_FILE_BYTES >> 20} MiB limit")
    try:
        return path.read_bytes()
    except OSError as e:
        raise _FileFormatError(f"{path}: cannot read ({e.strerror or e})") from None


#: The most a container's arrays may unpack to, all together (a 4K float64 depth image is 66 MB).
MAX_UNPACKED_BYTES = 256 << 20


def _check_array_bytes(shape, dtype, available: int, path: _Path, member: str = "") -> None:
    """Refuses an .npy header that declares more data than the file holds (before any allocation)."""
    count = 1
    for n in shape:
        count *= int(n)
    need = count * int(dtype.itemsize)
    where = f"{path}{f' [{member}]' if member else ''}"
    if need > MAX_UNPACKED_BYTES:
        raise _FileFormatError(
            f"{where}: declares a {tuple(shape)} {dtype} array of {need} bytes, more than the "
            f"{MAX_UNPACKED_BYTES >> 20} MiB read"
        )
    if need > available:
        raise _FileFormatError(
            f"{where}: declares a {tuple(shape)} {dtype} array of {need} bytes, but holds only {available}"
        )


def _load_npz(blob: bytes, path: _Path) -> dict:
    """The arrays of an .npz, each member's size checked against its header before it is unpacked."""
    import zipfile

    import numpy.lib.format as fmt

    try:
        zf = zipfile.ZipFile(_stdio.BytesIO(blob))
        out, total = {}, 0
        for info in zf.infolist():
            if not info.filename.endswith(".npy"):
                continue
            total += info.file_size
            if total > MAX_UNPACKED_BYTES:
                raise _FileFormatError(f"{path}: its arrays unpack to more than {MAX_UNPACKED_BYTES >> 20} MiB")
            with zf.open(info) as f:
                version = fmt.read_magic(f)
                header = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
                shape, _fortran, dtype = header(f)
                if dtype.hasobject:
                    raise _FileFormatError(f"{path} [{info.filename}]: holds Python objects (pickled); not read")
                _check_array_bytes(shape, dtype, info.file_size, path, info.filename)
            with zf.open(info) as f:
                out[info.filename[:-4]] = fmt.read_array(f, allow_pickle=False)
        return out
    except _FileFormatError:
        raise
    except Exception as e:  # noqa: BLE001 - any malformation of a user's file is a FileFormatError
        raise _FileFormatError(f"{path}: not a readable .npz file ({type(e).__name__}: {str(e)[:200]})") from None


def _load_npy(path: _Path) -> _Any:
    """An .npy array, or the dict of a pickled 0-d object array (6-DOF GraspNet frames), read
    without running pickled code."""
    import numpy.lib.format as fmt

    blob = _file_bytes(path)
    f = _stdio.BytesIO(blob)
    try:
        version = fmt.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(f)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = fmt.read_array_header_2_0(f)
        else:
            raise ValueError(f"unknown .npy version {version}")
        if not dtype.hasobject:
            _check_array_bytes(shape, dtype, len(blob) - f.tell(), path)
            f.seek(0)
            return _np.load(f, allow_pickle=False)
        obj = _NumpyOnlyUnpickler(f, encoding="latin1").load()
    except _FileFormatError:
        raise
    except Exception as e:  # noqa: BLE001 - any malformation of a user's file is a FileFormatError
        raise _FileFormatError(f"{path}: not a readable .npy file ({type(e).__name__}: {str(e)[:200]})") from None
    if isinstance(obj, _np.ndarray) and obj.dtype.hasobject and obj.shape == ():
        obj = obj.item()
    return obj


def _load_container(path: _Path) -> _Any:
    suffix = path.suffix.lower()
    if suffix == ".npy":
        return _load_npy(path)
    if suffix == ".npz":
        return _load_npz(_file_bytes(path), path)
    if suffix == ".png":
        try:
            return _png.decode_png(_file_bytes(path))
        except ValueError as e:
            raise _FileFormatError(f"{path}: {e}") from None
    raise _FileFormatError(f"{path}: unknown extension {path.suffix!r} for an image (expected .png, .npy or .npz)")


def _pick(d: dict, keys, path: _Path, what: str, required: bool = True) -> _Any:
    for k in keys:
        if k in d:
            return d[k]
    if required:
        raise _FileFormatError(
            f"{path}: no {what} in the file (looked for {', '.join(keys)}; it holds {', '.join(map(str, d))})"
        )
    return None


def _depth_metres(raw: _Any, path: _Path, depth_scale: _Optional[float]) -> _np.ndarray:
    a = _np.asarray(raw)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim != 2 or a.size == 0:
        raise _FileFormatError(f"{path}: expected a depth image of shape (H, W), got {a.shape}")
    if a.dtype.kind not in "fiu":
        raise _FileFormatError(f"{path}: depth must be numbers, got dtype {a.dtype}")
    if depth_scale is None:
        depth_scale = 1.0 if a.dtype.kind == "f" else 0.001
    if not (isinstance(depth_scale, (int, float)) and _np.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"depth_scale: metres per depth unit must be finite and > 0, got {depth_scale!r}")
    return a.astype(_np.float64) * float(depth_scale)


def read_depth(path, depth_scale: _Optional[float] = None) -> _np.ndarray:
    """A depth image in metres, (H, W) float64 (invalid pixels keep their 0 / NaN).

    Formats: 16-bit (or 8-bit) greyscale PNG; .npy holding an (H, W) array; .npz holding an array
    named depth (or a single array); a pickled .npy dict with a "depth" entry (6-DOF GraspNet
    frames; read without running pickled code: only numpy arrays are accepted).
    depth_scale: metres per stored unit; default 0.001 for integer images (millimetres, the usual
    16-bit PNG convention of RealSense, Kinect and the BOP/GraspNet datasets) and 1 for floats.
    Raises graspxfer.FileFormatError naming the file when it is missing, malformed or not a depth image.
    """
    p = _Path(_os.fsdecode(path))
    obj = _load_container(p)
    if isinstance(obj, dict):
        if depth_scale is None and "depth_scale" in obj:
            depth_scale = float(_np.asarray(obj["depth_scale"]))
        obj = _pick(obj, _DEPTH_KEYS, p, "depth image") if (len(obj) != 1) else next(iter(obj.values()))
    return _depth_metres(obj, p, depth_scale)


def _as_K(a: _Any, where: str) -> _np.ndarray:
    K = _np.asarray(a)
    if K.dtype.kind not in "fiu" or K.size != 9:
        raise _FileFormatError(f"{where}: expected a 3x3 camera matrix, got shape {K.shape} dtype {K.dtype}")
    K = K.astype(_np.float64).reshape(3, 3)
    try:
        Intrinsics(K)  # the C++ check: finite, fx, fy > 0, last row (0, 0, 1)
    except ValueError as e:
        raise _FileFormatError(f"{where}: {e}") from None
    return K


def read_camera_matrix(path) -> _np.ndarray:
    """The 3x3 camera matrix K of an intrinsics file: .json/.yaml (see read_intrinsics), .npy/.npz
    (a 3x3 array, or an entry K / intrinsics_matrix / camera_matrix) or .txt (9 numbers)."""
    p = _Path(_os.fsdecode(path))
    suffix = p.suffix.lower()
    if suffix in (".json", ".yaml", ".yml"):
        return _np.asarray(read_intrinsics(str(p)).K)
    if suffix == ".txt":
        try:
            values = [float(v) for v in _file_bytes(p).decode("utf-8", "replace").replace(",", " ").split()]
        except ValueError as e:
            raise _FileFormatError(f"{p}: expected 9 numbers (K row-major): {e}") from None
        return _as_K(_np.asarray(values), str(p))
    obj = _load_container(p)
    if isinstance(obj, dict):
        obj = _pick(obj, _K_KEYS, p, "camera matrix")
    return _as_K(obj, str(p))


def _as_rgb(a: _Any, where: str, shape: tuple) -> _np.ndarray:
    img = _np.asarray(a)
    if img.ndim == 2:
        img = _np.repeat(img[..., None], 3, axis=2)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]
    if img.ndim != 3 or img.shape[2] != 3:
        raise _FileFormatError(f"{where}: expected a colour image (H, W, 3), got shape {img.shape}")
    if img.dtype == _np.uint16:
        img = (img >> 8).astype(_np.uint8)
    elif img.dtype.kind == "f":
        if not _np.isfinite(img).all():
            raise _FileFormatError(f"{where}: colour image has non-finite values")
        img = _np.clip(_np.round(img * (255.0 if img.max() <= 1.0 else 1.0)), 0, 255).astype(_np.uint8)
    elif img.dtype != _np.uint8:
        if img.dtype.kind not in "iu" or img.min() < 0 or img.max() > 255:
            raise _FileFormatError(f"{where}: expected 0..255 colour values, got dtype {img.dtype}")
        img = img.astype(_np.uint8)
    if img.shape[:2] != tuple(shape):
        raise _FileFormatError(
            f"{where}: colour image is {img.shape[1]} x {img.shape[0]}, the depth image "
            f"{shape[1]} x {shape[0]}: they must be aligned (registered) pixel for pixel"
        )
    return _np.ascontiguousarray(img)


def read_rgb(path, shape: _Optional[tuple] = None) -> _np.ndarray:
    """A colour image (H, W, 3) uint8 from .png (own reader), .npy/.npz, or any format matplotlib
    reads (.jpg through Pillow). `shape` (H, W), when given, must match."""
    p = _Path(_os.fsdecode(path))
    if p.suffix.lower() in (".png", ".npy", ".npz"):
        obj = _load_container(p)
        if isinstance(obj, dict):
            obj = _pick(obj, _RGB_KEYS, p, "colour image")
    else:
        _file_bytes(p)
        try:
            import matplotlib.image as mpimg

            obj = mpimg.imread(str(p))
        except Exception as e:  # noqa: BLE001
            raise _FileFormatError(f"{p}: cannot read the colour image ({type(e).__name__}: {str(e)[:200]})") from None
    img = _np.asarray(obj)
    return _as_rgb(img, str(p), img.shape[:2] if shape is None else shape)


def read_depth_frame(
    depth, intrinsics: _Any = None, rgb: _Any = None, depth_scale: _Optional[float] = None
) -> DepthFrame:
    """A depth image with its camera matrix (and colours), from files or arrays.

    depth : a depth file (see read_depth) or an (H, W) array in metres.
    intrinsics : an intrinsics file (.json/.yaml: read_intrinsics; .npy/.npz/.txt:
        read_camera_matrix), an Intrinsics, a 3x3 array, or None when the depth file itself holds
        K (a .npz/.npy dict with K / intrinsics_matrix / camera_matrix, as 6-DOF GraspNet frames).
    rgb : a colour file, an (H, W, 3) array, or None (a container's "image"/"rgb" entry is used
        when present).
    depth_scale : metres per stored depth unit (default: from the intrinsics file's depth_scale,
        else 0.001 for integer images and 1 for float ones).
    """
    K = rgb_img = None
    if isinstance(intrinsics, Intrinsics):
        K = _np.asarray(intrinsics.K)
        depth_scale = depth_scale if depth_scale is not None or not intrinsics.depth_scale else intrinsics.depth_scale
    elif isinstance(intrinsics, (str, bytes, _os.PathLike)):
        p = _Path(_os.fsdecode(intrinsics))
        if p.suffix.lower() in (".json", ".yaml", ".yml"):
            ins = read_intrinsics(str(p))
            K = _np.asarray(ins.K)
            if depth_scale is None and ins.depth_scale:
                depth_scale = ins.depth_scale
        else:
            K = read_camera_matrix(p)
    elif intrinsics is not None:
        try:
            K = _as_K(intrinsics, "intrinsics")
        except _FileFormatError as e:
            raise ValueError(str(e)) from None
    if isinstance(depth, (str, bytes, _os.PathLike)):
        p = _Path(_os.fsdecode(depth))
        source = str(p)
        obj = _load_container(p)
        if isinstance(obj, dict):
            if K is None:
                Kraw = _pick(obj, _K_KEYS, p, "camera matrix (give the intrinsics)", required=False)
                if Kraw is None:
                    raise _FileFormatError(
                        f"{p}: holds no camera matrix (K, intrinsics_matrix or camera_matrix): give the intrinsics file"
                    )
                K = _as_K(Kraw, f"{p}: camera matrix")
            if rgb is None:
                raw_rgb = _pick(obj, _RGB_KEYS, p, "colour image", required=False)
                rgb_img = raw_rgb
            if depth_scale is None and "depth_scale" in obj:
                depth_scale = float(_np.asarray(obj["depth_scale"]))
            obj = _pick(obj, _DEPTH_KEYS, p, "depth image")
        d = _depth_metres(obj, p, depth_scale)
    else:
        source = "<array>"
        d = _np.asarray(depth, dtype=_np.float64) * (1.0 if depth_scale is None else float(depth_scale))
        if d.ndim != 2:
            raise ValueError(f"depth: expected an (H, W) array, got shape {d.shape}")
    if K is None:
        raise ValueError(
            "intrinsics: needed (a file, an Intrinsics or a 3x3 K): the depth input holds no camera matrix"
        )
    if isinstance(rgb, (str, bytes, _os.PathLike)):
        rgb_img = read_rgb(rgb, d.shape)
    elif rgb is not None:
        try:
            rgb_img = _as_rgb(rgb, "rgb", d.shape)
        except _FileFormatError as e:
            raise ValueError(str(e)) from None
    elif rgb_img is not None:
        rgb_img = _as_rgb(rgb_img, f"{source}: colour image", d.shape)
    return DepthFrame(d, K, rgb_img, source)


def read_depth_cloud(
    depth, intrinsics: _Any = None, rgb: _Any = None, depth_scale: _Optional[float] = None
) -> CloudData:
    """read_depth_frame then cloud_from_depth: the organised camera-frame cloud (NaN rows for
    pixels without depth, colours when there is a colour image)."""
    f = read_depth_frame(depth, intrinsics, rgb, depth_scale)
    return cloud_from_depth(f.depth, f.K, 1.0, f.rgb)


def write_depth_png(path, depth_m: _Any, depth_scale: float = 0.001) -> None:
    """Writes a depth image in metres as a 16-bit PNG of depth / depth_scale units (0 = no depth:
    NaN, inf, <= 0 and values beyond 65535 units)."""
    d = _np.asarray(depth_m, dtype=_np.float64)
    if d.ndim != 2 or d.size == 0:
        raise ValueError(f"depth_m: expected an (H, W) array, got shape {d.shape}")
    if not (_np.isfinite(depth_scale) and depth_scale > 0):
        raise ValueError(f"depth_scale: must be finite and > 0, got {depth_scale!r}")
    units = _np.where(_np.isfinite(d) & (d > 0), _np.round(d / depth_scale), 0.0)
    units[units > 65535] = 0
    blob = _png.encode_png(units.astype(_np.uint16))
    from ._files import write_atomically

    write_atomically(path, blob)


# ----------------------------------------------------------------------------------------------
# Meshes as object clouds


def default_mesh_scale(path) -> float:
    """The unit of a mesh file by graspxfer's naming convention: 0.001 for *_mm files, else 1 (m)."""
    return 0.001 if "_mm" in _Path(_os.fsdecode(path)).stem else 1.0


def mesh_cloud(mesh: _Any, n: int = 2000, seed: int = 0, scale: _Optional[float] = None):
    """(points, normals): n points spread over a mesh's surface by area, with outward normals.

    mesh : a Mesh or a mesh file (.obj/.ply; `scale` default: default_mesh_scale).
    Normals are the triangles' (right-hand rule); when the mesh's winding is inward overall
    (negative signed volume) every normal is flipped, so a closed mesh's normals point out.
    """
    if not isinstance(mesh, Mesh):
        mesh = read_mesh(_os.fsdecode(mesh), default_mesh_scale(mesh) if scale is None else scale)
    elif scale is not None:
        mesh = Mesh(_np.asarray(mesh.vertices) * scale, mesh.triangles)
    if isinstance(n, bool) or not isinstance(n, (int, _np.integer)) or n < 1:
        raise ValueError(f"n: expected a positive number of points, got {n!r}")
    points, normals = sample_surface(mesh, int(n), int(seed), return_normals=True)
    if mesh_signed_volume(mesh) < 0:
        normals = -normals
    return _np.ascontiguousarray(points), _np.ascontiguousarray(normals)


def mesh_signed_volume(mesh: Mesh) -> float:
    """Signed volume of a mesh (m^3; > 0 when its triangles wind counter-clockwise seen from outside):
    ``mesh.volume``."""
    if not isinstance(mesh, Mesh):
        raise TypeError(f"mesh: expected a graspxfer.io.Mesh, got {type(mesh).__name__}")
    return float(mesh.volume)


from ._stable_pose import stable_pose  # noqa: E402, F401 (moved; re-exported)
