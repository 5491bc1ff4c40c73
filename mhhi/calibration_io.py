"""Reading and writing camera calibration files.

Formats
-------
* **EasyMocap** (OpenCV ``FileStorage`` YAML), a pair of files in one folder:

  - ``intri.yml``: ``names`` (sequence of camera names) and per camera ``K_<name>``
    (3x3), ``dist_<name>`` (1x5, ``k1 k2 p1 p2 k3``); this module also writes
    ``H_<name>`` / ``W_<name>`` (image height / width, ints), which EasyMocap reads too.
  - ``extri.yml``: ``names`` and per camera ``R_<name>`` (Rodrigues vector, 3x1),
    ``Rot_<name>`` (3x3 rotation) and ``T_<name>`` (3x1); ``x_cam = Rot X + T``.

  Units are whatever the calibration used; this suite writes metres.
* **CMU Panoptic** ``calibration_<seq>.json``: ``{"calibDataSource": ..., "cameras":
  [{"name", "type", "resolution": [w, h], "panel", "node", "K", "distCoef", "R",
  "t": [[tx], [ty], [tz]]}, ...]}`` in centimetres with a Y-down world. With
  ``convert_world=True`` we map it to this suite's frame (metres, Z up) with
  ``X_ours = A X_pan / 100``, ``A = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]``; since
  ``x_cam[cm] = R X_pan + t``, the camera in our frame is ``R' = R A^T``, ``t' = t / 100``
  (camera frame in metres; ``K`` and distortion unchanged).
* **mhhi** plain JSON: ``{"format": "mhhi-calibration", "version": 1, "cameras":
  [Camera.to_dict(), ...]}``.
* **Pose2Sim** ``Calib.toml`` (OpenCV convention, metres): one table per camera with
  ``name``, ``size = [w, h]``, ``matrix`` (3x3), ``distortions = [k1, k2, p1, p2]`` (a fifth
  value ``k3`` is accepted and written when non-zero), ``rotation`` (Rodrigues vector),
  ``translation`` (``x_cam = Rodrigues(rotation) X + translation``), ``fisheye = false``; plus a
  ``[metadata]`` table (ignored on reading). Tables ``metadata``, ``capture_volume``,
  ``charuco`` and ``checkerboard`` are not cameras.

:func:`read_rig` reads any of them by its path (a folder or file of EasyMocap, a ``.toml``,
a ``.json`` of Panoptic or of this suite, told apart by content).

Every writer is atomic per file (:mod:`mhhi.atomic`: temporary sibling, then
``os.replace``; on any error the temporary is removed and an existing file is left
untouched). ``write_easymocap`` serialises both files in memory, writes both temporaries,
then renames ``extri.yml`` and ``intri.yml`` in turn: a failure before the renames leaves
both old files untouched; only a failure between the two renames (one ``os.replace``
call) could leave a new ``extri.yml`` beside an old ``intri.yml``.

All reading errors are :class:`CalibrationError` (a ``ValueError``) naming the file,
the key, what was found and what was expected; a missing file raises
:class:`CalibrationFileNotFoundError` (both a ``CalibrationError`` and a
``FileNotFoundError``).
"""
from __future__ import annotations

import json
import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .atomic import atomic_path, atomic_write_text, write_json_atomic
from .camera import Camera
from .rig import Rig

#: Rotation taking Panoptic world coordinates (Y down) to ours (Z up): ``X_ours = A X_pan``.
PANOPTIC_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: Panoptic length unit in metres (centimetres).
PANOPTIC_UNIT_M = 0.01

MHHI_FORMAT = "mhhi-calibration"
MHHI_VERSION = 1

INTRI_NAME = "intri.yml"
EXTRI_NAME = "extri.yml"

_EASYMOCAP_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")
_PANOPTIC_NAME_RE = re.compile(r"^(\d+)_(\d+)$")


class CalibrationError(ValueError):
    """A calibration file is malformed or inconsistent (message names file, key, value)."""


class CalibrationFileNotFoundError(CalibrationError, FileNotFoundError):
    """A calibration file that must exist does not."""


# --------------------------------------------------------------------------- helpers


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise CalibrationFileNotFoundError(f"calibration file {path} does not exist")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"{path}: not UTF-8 text ({exc})") from exc


def _camera(path: Any, **kw: Any) -> Camera:
    try:
        return Camera(**kw)
    except ValueError as exc:
        raise CalibrationError(f"{path}: {exc}") from exc


def _rig(path: Any, cameras: list[Camera]) -> Rig:
    try:
        return Rig(cameras)
    except ValueError as exc:
        raise CalibrationError(f"{path}: {exc}") from exc


def _load_json(path: Path) -> Any:
    text = _read_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from exc


# --------------------------------------------------------------------------- EasyMocap


def _open_yaml(path: Path) -> cv2.FileStorage:
    text = _read_text(path)
    try:
        fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
        ok = fs.isOpened()
    except Exception as exc:  # cv2.error, or SystemError from the bindings on parse errors
        cause = exc.__cause__ or exc
        raise CalibrationError(f"{path}: not a readable OpenCV YAML file: {str(cause).strip()}") from exc
    if not ok:
        raise CalibrationError(f"{path}: not a readable OpenCV YAML file")
    return fs


def _yaml_names(fs: cv2.FileStorage, path: Path) -> list[str]:
    node = fs.getNode("names")
    if node.empty() or node.isNone():
        raise CalibrationError(f"{path}: missing key 'names' (a sequence of camera names)")
    if not node.isSeq():
        raise CalibrationError(f"{path}: key 'names' must be a sequence of camera names")
    names = []
    for i in range(node.size()):
        el = node.at(i)
        if el.isString():
            names.append(el.string())
        elif el.isInt() or (el.isReal() and float(el.real()).is_integer()):
            names.append(str(int(el.real())))  # as EasyMocap reads unquoted numeric names
        else:
            raise CalibrationError(f"{path}: names[{i}] must be a string, got node type {el.type()}")
    names = [n for n in names if n != "none"]  # OpenCV 3.4 writers' sentinel
    if not names:
        raise CalibrationError(f"{path}: 'names' is empty; expected at least one camera name")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CalibrationError(f"{path}: 'names' lists duplicated cameras {dup}")
    return names


def _yaml_mat(
    fs: cv2.FileStorage, path: Path, key: str, shapes: tuple[tuple[int, int], ...], required: bool = True
) -> np.ndarray | None:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        if required:
            raise CalibrationError(f"{path}: missing key {key!r}")
        return None
    try:
        mat = node.mat() if node.isMap() else None
    except Exception:  # cv2.error: a map that is not an opencv-matrix
        mat = None
    if mat is None:
        raise CalibrationError(f"{path}: key {key!r} must be an opencv-matrix, got node type {node.type()}")
    mat = np.asarray(mat, dtype=np.float64)
    if mat.ndim == 1:
        mat = mat[:, None]
    if mat.shape not in shapes:
        want = " or ".join(f"{r}x{c}" for r, c in shapes)
        raise CalibrationError(
            f"{path}: key {key!r} has shape {mat.shape[0]}x{mat.shape[1]}, expected {want}"
        )
    return mat


def _yaml_int(fs: cv2.FileStorage, path: Path, key: str) -> int | None:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        return None
    if not (node.isInt() or node.isReal()) or not float(node.real()).is_integer() or node.real() <= 0:
        raise CalibrationError(f"{path}: key {key!r} must be a positive integer image size")
    return int(node.real())


def read_easymocap(folder: str | os.PathLike, image_size: Any = None) -> Rig:
    """Read EasyMocap's ``intri.yml`` / ``extri.yml`` from ``folder``.

    Cameras come in the order of ``names`` in ``intri.yml``. Rotation: ``Rot_<name>`` if
    present (it must then agree with the Rodrigues vector ``R_<name>`` to 1e-6), else
    ``cv2.Rodrigues(R_<name>)``. ``dist_<name>`` may have 4 or 5 coefficients (k3 = 0
    if 4). Image sizes come from ``W_<name>`` / ``H_<name>``; for cameras without them
    ``image_size = (width, height)`` must be given (it must agree where the file has sizes),
    or a function of the camera name returning that camera's ``(width, height)`` (or None), asked
    only for the cameras without them.

    Returns
    -------
    Rig with ``x_cam = Rot @ X + T`` (units as in the file).
    """
    folder = Path(folder)
    intri_p, extri_p = folder / INTRI_NAME, folder / EXTRI_NAME
    for p in (intri_p, extri_p):
        if not p.is_file():
            raise CalibrationFileNotFoundError(
                f"EasyMocap calibration {p} does not exist (expected {INTRI_NAME} and {EXTRI_NAME} in {folder})"
            )
    def size_of(name: str) -> tuple[int, int] | None:
        size = image_size(name) if callable(image_size) else image_size
        if size is None:
            return None
        try:
            iw, ih = (int(v) for v in size)
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"image_size must be (width, height) integers, got {size!r}") from exc
        if iw <= 0 or ih <= 0:
            raise CalibrationError(f"image_size must be positive (width, height), got {size!r}")
        return iw, ih

    if image_size is not None and not callable(image_size):
        size_of("")  # a bad fixed size is an error even when every camera has W_/H_
    intri = _open_yaml(intri_p)
    extri = _open_yaml(extri_p)
    names = _yaml_names(intri, intri_p)
    ext_names_node = extri.getNode("names")
    if not (ext_names_node.empty() or ext_names_node.isNone()):
        ext_names = _yaml_names(extri, extri_p)
        if set(ext_names) != set(names):
            raise CalibrationError(
                f"{extri_p}: 'names' {ext_names} differ from {intri_p} 'names' {names}"
            )
    cams = []
    for n in names:
        K = _yaml_mat(intri, intri_p, f"K_{n}", ((3, 3),))
        dist = _yaml_mat(intri, intri_p, f"dist_{n}", ((1, 5), (5, 1), (1, 4), (4, 1)))
        dist = dist.reshape(-1)
        if dist.size == 4:
            dist = np.append(dist, 0.0)
        rvec = _yaml_mat(extri, extri_p, f"R_{n}", ((3, 1), (1, 3)))
        T = _yaml_mat(extri, extri_p, f"T_{n}", ((3, 1), (1, 3)))
        Rot = _yaml_mat(extri, extri_p, f"Rot_{n}", ((3, 3),), required=False)
        R_from_vec = cv2.Rodrigues(rvec.reshape(3, 1))[0]
        if Rot is None:
            Rot = R_from_vec
        elif np.abs(Rot - R_from_vec).max() > 1e-6:
            raise CalibrationError(
                f"{extri_p}: Rot_{n} and Rodrigues(R_{n}) disagree (max difference "
                f"{np.abs(Rot - R_from_vec).max():.3g}); expected the same rotation"
            )
        W = _yaml_int(intri, intri_p, f"W_{n}")
        H = _yaml_int(intri, intri_p, f"H_{n}")
        if (W is None) != (H is None):
            missing = f"W_{n}" if W is None else f"H_{n}"
            raise CalibrationError(f"{intri_p}: has one image-size key for camera {n!r} but is missing {missing!r}")
        given = size_of(n) if image_size is not None and (W is None or not callable(image_size)) else None
        if W is None:
            if given is None:
                raise CalibrationError(
                    f"{intri_p}: no image size (W_{n}/H_{n}) for camera {n!r}; "
                    f"pass image_size=(width, height) to read_easymocap"
                )
            W, H = given
        elif given is not None and (W, H) != given:
            raise CalibrationError(
                f"{intri_p}: camera {n!r} has image size {W}x{H} (W_{n}/H_{n}) but "
                f"image_size={given!r} was passed"
            )
        cams.append(_camera(folder, name=n, K=K, dist=dist, R=Rot, t=T.reshape(3), width=W, height=H))
    return _rig(folder, cams)


def _yaml_string(filename: str, write: Any) -> str:
    fs = cv2.FileStorage(filename, cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    write(fs)
    return fs.releaseAndGetString()


def _write_names(fs: cv2.FileStorage, names: list[str]) -> None:
    fs.startWriteStruct("names", cv2.FileNode_SEQ)
    for n in names:
        fs.write("", n)
    fs.endWriteStruct()


def easymocap_yaml(rig: Rig) -> tuple[str, str]:
    """The text of ``intri.yml`` and ``extri.yml`` for ``rig`` (see :func:`write_easymocap`)."""
    for cam in rig:
        if not _EASYMOCAP_NAME_RE.match(cam.name):
            raise ValueError(
                f"camera name {cam.name!r} cannot be an EasyMocap key suffix; expected only "
                f"letters, digits, '_' and '-'"
            )

    def intri(fs: cv2.FileStorage) -> None:
        _write_names(fs, rig.names)
        for c in rig:
            fs.write(f"K_{c.name}", c.K)
            fs.write(f"dist_{c.name}", c.dist.reshape(1, 5))
            fs.write(f"H_{c.name}", int(c.height))
            fs.write(f"W_{c.name}", int(c.width))

    def extri(fs: cv2.FileStorage) -> None:
        _write_names(fs, rig.names)
        for c in rig:
            fs.write(f"R_{c.name}", cv2.Rodrigues(c.R)[0].reshape(3, 1))
            fs.write(f"Rot_{c.name}", c.R)
            fs.write(f"T_{c.name}", c.t.reshape(3, 1))

    return _yaml_string(INTRI_NAME, intri), _yaml_string(EXTRI_NAME, extri)


def write_easymocap(rig: Rig, folder: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``rig`` as EasyMocap ``intri.yml`` and ``extri.yml`` in ``folder`` (created if needed).

    Keys as in the module docstring; ``H_<name>``/``W_<name>`` carry the image size.
    Camera names must consist of letters, digits, '_' and '-'. Both files are built in
    memory first; each is written atomically. Returns the two paths.
    """
    intri_text, extri_text = easymocap_yaml(rig)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    intri_p, extri_p = folder / INTRI_NAME, folder / EXTRI_NAME
    with atomic_path(intri_p) as t_intri, atomic_path(extri_p) as t_extri:
        with open(t_intri, "x", encoding="utf-8", newline="\n") as f:
            f.write(intri_text)
        with open(t_extri, "x", encoding="utf-8", newline="\n") as f:
            f.write(extri_text)
    return intri_p, extri_p


# --------------------------------------------------------------------------- Panoptic


def _pan_array(path: Path, where: str, cam: dict, key: str, shapes: tuple[tuple[int, ...], ...]) -> np.ndarray:
    if key not in cam:
        raise CalibrationError(f"{path}: {where} is missing key {key!r}")
    try:
        a = np.array(cam[key], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{path}: {where} key {key!r} must be numeric, got {cam[key]!r}") from exc
    if a.shape not in shapes:
        want = " or ".join(str(s) for s in shapes)
        raise CalibrationError(f"{path}: {where} key {key!r} has shape {a.shape}, expected {want}")
    return a


def read_panoptic(
    path: str | os.PathLike, camera_type: str | None = "hd", convert_world: bool = True
) -> Rig:
    """Read a CMU Panoptic ``calibration_<seq>.json``.

    Keeps the cameras whose ``type`` equals ``camera_type`` (``"hd"``, ``"vga"``,
    ``"kinect-color"``, ...; ``None`` keeps all), in file order, named by their ``name``.
    With ``convert_world`` (default) poses are converted to this suite's world (metres,
    Z up): ``R' = R A^T``, ``t' = t / 100`` with ``A`` = :data:`PANOPTIC_TO_WORLD`;
    otherwise ``R`` and ``t`` are kept as in the file (centimetres, Y down).
    """
    path = Path(path)
    data = _load_json(path)
    if not isinstance(data, dict) or "cameras" not in data:
        keys = list(data) if isinstance(data, dict) else type(data).__name__
        raise CalibrationError(
            f"{path}: not a Panoptic calibration: expected a JSON object with key 'cameras', got {keys}"
        )
    entries = data["cameras"]
    if not isinstance(entries, list):
        raise CalibrationError(f"{path}: 'cameras' must be a list, got {type(entries).__name__}")
    cams = []
    types_found = []
    for i, cam in enumerate(entries):
        if not isinstance(cam, dict):
            raise CalibrationError(f"{path}: cameras[{i}] must be an object, got {type(cam).__name__}")
        where = f"cameras[{i}] (name {cam.get('name')!r})"
        if camera_type is not None:
            if "type" not in cam:
                raise CalibrationError(f"{path}: {where} is missing key 'type' (needed to select {camera_type!r})")
            types_found.append(cam["type"])
            if cam["type"] != camera_type:
                continue
        if "name" not in cam:
            raise CalibrationError(f"{path}: {where} is missing key 'name'")
        name = str(cam["name"])
        K = _pan_array(path, where, cam, "K", ((3, 3),))
        dist = _pan_array(path, where, cam, "distCoef", ((5,), (1, 5), (5, 1)))
        R = _pan_array(path, where, cam, "R", ((3, 3),))
        t = _pan_array(path, where, cam, "t", ((3, 1), (3,), (1, 3))).reshape(3)
        res = _pan_array(path, where, cam, "resolution", ((2,),))
        if not np.all(res == np.round(res)) or np.any(res <= 0):
            raise CalibrationError(f"{path}: {where} 'resolution' must be positive integers [w, h], got {cam['resolution']!r}")
        if convert_world:
            R = R @ PANOPTIC_TO_WORLD.T
            t = t * PANOPTIC_UNIT_M
        cams.append(_camera(path, name=name, K=K, dist=dist.reshape(5), R=R, t=t,
                            width=int(res[0]), height=int(res[1])))
    if not cams:
        raise CalibrationError(
            f"{path}: no cameras of type {camera_type!r}; types in the file: {sorted(set(map(str, types_found)))}"
        )
    return _rig(path, cams)


def panoptic_dict(
    rig: Rig, camera_type: str = "hd", convert_world: bool = True, calib_data_source: str = "mhhi"
) -> dict[str, Any]:
    """The Panoptic calibration object for ``rig`` (inverse of :func:`read_panoptic`).

    ``R = R' A``, ``t = 100 t'`` when ``convert_world``. ``panel`` / ``node`` come from names
    of the form ``"PP_NN"``, otherwise ``panel = 0`` and ``node`` = camera index.
    """
    cams = []
    for i, c in enumerate(rig):
        R, t = c.R, c.t
        if convert_world:
            R = R @ PANOPTIC_TO_WORLD
            t = t / PANOPTIC_UNIT_M
        m = _PANOPTIC_NAME_RE.match(c.name)
        panel, node = (int(m.group(1)), int(m.group(2))) if m else (0, i)
        cams.append({
            "name": c.name,
            "type": camera_type,
            "resolution": [c.width, c.height],
            "panel": panel,
            "node": node,
            "K": c.K.tolist(),
            "distCoef": c.dist.tolist(),
            "R": R.tolist(),
            "t": t.reshape(3, 1).tolist(),
        })
    return {"calibDataSource": calib_data_source, "cameras": cams}


def write_panoptic(
    rig: Rig,
    path: str | os.PathLike,
    camera_type: str = "hd",
    convert_world: bool = True,
    calib_data_source: str = "mhhi",
) -> Path:
    """Write ``rig`` as a Panoptic calibration JSON at ``path`` (atomically; parent must exist).

    With ``convert_world`` (default) the rig is taken to be in this suite's frame and
    written in Panoptic's (centimetres, Y down), so :func:`read_panoptic` returns it
    unchanged (``t`` up to float rounding of ``* 100 / 100``).
    """
    return write_json_atomic(path, panoptic_dict(rig, camera_type, convert_world, calib_data_source))


# --------------------------------------------------------------------------- Pose2Sim TOML

#: top-level TOML tables of a Pose2Sim calibration that are not cameras
POSE2SIM_NON_CAMERA_TABLES = ("metadata", "capture_volume", "charuco", "checkerboard")
_TOML_BARE_KEY_RE = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_array(path: Path, where: str, table: dict, key: str, shapes: tuple[tuple[int, ...], ...]) -> np.ndarray:
    if key not in table:
        raise CalibrationError(f"{path}: {where} is missing key {key!r}")
    v = table[key]
    try:
        a = np.array(v, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{path}: {where} key {key!r} must be numeric, got {v!r}") from exc
    if a.shape not in shapes or not np.all(np.isfinite(a)):
        want = " or ".join(str(list(s)) for s in shapes)
        raise CalibrationError(f"{path}: {where} key {key!r} must be finite numbers of shape {want}, got {v!r}")
    return a


def read_pose2sim(path: str | os.PathLike) -> Rig:
    """Read a Pose2Sim calibration TOML (format in the module docstring).

    Cameras come in table order, named by their ``name`` value; ``dist = (k1, k2, p1, p2,
    k3)`` with ``k3 = 0`` when ``distortions`` has 4 values; ``R = cv2.Rodrigues(rotation)``,
    ``t = translation``. ``fisheye = true`` is refused (fisheye models are not supported).
    """
    path = Path(path)
    text = _read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{path}: not a readable TOML file: {exc}") from exc
    cams = []
    for key, table in data.items():
        if key in POSE2SIM_NON_CAMERA_TABLES or not isinstance(table, dict):
            continue
        where = f"camera table [{key}]"
        name = table.get("name")
        if not isinstance(name, str) or not name:
            raise CalibrationError(f"{path}: {where} key 'name' must be a non-empty string, got {name!r}")
        fisheye = table.get("fisheye", False)
        if not isinstance(fisheye, bool):
            raise CalibrationError(f"{path}: {where} key 'fisheye' must be true or false, got {fisheye!r}")
        if fisheye:
            raise CalibrationError(f"{path}: {where} has fisheye = true; only the OpenCV pinhole model is supported")
        size = _toml_array(path, where, table, "size", ((2,),))
        if not np.all(size == np.round(size)) or np.any(size <= 0):
            raise CalibrationError(f"{path}: {where} key 'size' must be positive integers [w, h], got {table['size']!r}")
        K = _toml_array(path, where, table, "matrix", ((3, 3),))
        dist = _toml_array(path, where, table, "distortions", ((4,), (5,)))
        if dist.size == 4:
            dist = np.append(dist, 0.0)
        rvec = _toml_array(path, where, table, "rotation", ((3,),))
        t = _toml_array(path, where, table, "translation", ((3,),))
        R = cv2.Rodrigues(rvec.reshape(3, 1))[0]
        cams.append(_camera(f"{path}: {where}", name=name, K=K, dist=dist, R=R, t=t,
                            width=int(size[0]), height=int(size[1])))
    if not cams:
        raise CalibrationError(
            f"{path}: no camera tables (a Pose2Sim calibration has one table per camera with keys "
            f"name, size, matrix, distortions, rotation, translation); found tables {list(data)}"
        )
    return _rig(path, cams)


def _toml_float(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot write non-finite number {x!r} to TOML")
    return repr(x)  # shortest repr round-trips exactly; "1e-05" and "2.5" are valid TOML floats


def _toml_list(values: Any) -> str:
    return "[ " + ", ".join(_toml_float(v) for v in values) + "]"


def pose2sim_toml(rig: Rig) -> str:
    """The text of a Pose2Sim calibration TOML for ``rig`` (see :func:`write_pose2sim`)."""
    lines = []
    for c in rig:
        if c.name in POSE2SIM_NON_CAMERA_TABLES:
            raise ValueError(f"camera name {c.name!r} is reserved in a Pose2Sim calibration; rename the camera")
        header = c.name if _TOML_BARE_KEY_RE.match(c.name) else json.dumps(c.name)
        d = c.dist if c.dist[4] != 0 else c.dist[:4]
        rvec = cv2.Rodrigues(c.R)[0].reshape(3)
        lines += [
            f"[{header}]",
            f"name = {json.dumps(c.name)}",
            f"size = [ {c.width}, {c.height}]",
            "matrix = [ " + ", ".join(_toml_list(row) for row in c.K) + "]",
            f"distortions = {_toml_list(d)}",
            f"rotation = {_toml_list(rvec)}",
            f"translation = {_toml_list(c.t)}",
            "fisheye = false",
            "",
        ]
    lines += ["[metadata]", "adjusted = false", "error = 0.0", ""]
    return "\n".join(lines)


def write_pose2sim(rig: Rig, path: str | os.PathLike) -> Path:
    """Write ``rig`` as a Pose2Sim calibration TOML at ``path`` (atomically; parent must exist).

    Table keys are the camera names (quoted where not bare TOML keys); numbers are written
    with Python's shortest round-trip ``repr``, so :func:`read_pose2sim` returns ``K``,
    ``dist`` and ``t`` exactly and ``R`` up to the Rodrigues round trip (~1e-15).
    """
    return atomic_write_text(Path(path), pose2sim_toml(rig))


# --------------------------------------------------------------------------- any rig


def read_rig(path: str | os.PathLike) -> Rig:
    """Read a rig from any supported calibration, chosen by ``path``.

    * a folder holding ``intri.yml`` and ``extri.yml``, or one of those two files: EasyMocap
      (:func:`read_easymocap`);
    * a ``.toml`` file: Pose2Sim (:func:`read_pose2sim`);
    * a ``.json`` file: this suite's (``"format": "mhhi-calibration"``, :func:`read_json`) or
      CMU Panoptic (a ``cameras`` list whose entries have ``K`` and ``distCoef``;
      :func:`read_panoptic` with its ``hd`` cameras, or all cameras when none has a ``type``).

    Anything else raises one :class:`CalibrationError` naming the path and the accepted forms.
    """
    path = Path(path)
    accepted = (f"expected a folder with {INTRI_NAME} and {EXTRI_NAME} (EasyMocap), a .toml "
                f"(Pose2Sim) or a .json (Panoptic or mhhi-calibration)")
    if path.is_dir():
        if (path / INTRI_NAME).is_file() or (path / EXTRI_NAME).is_file():
            return read_easymocap(path)
        raise CalibrationError(f"{path}: folder without {INTRI_NAME} / {EXTRI_NAME}; {accepted}")
    if not path.exists():
        raise CalibrationFileNotFoundError(f"calibration {path} does not exist; {accepted}")
    if path.name in (INTRI_NAME, EXTRI_NAME):
        return read_easymocap(path.parent)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return read_pose2sim(path)
    if suffix == ".json":
        data = _load_json(path)
        if isinstance(data, dict) and "format" in data:
            return read_json(path)
        cams = data.get("cameras") if isinstance(data, dict) else None
        if isinstance(cams, list) and cams and all(isinstance(c, dict) and "K" in c and "distCoef" in c for c in cams):
            has_type = any("type" in c for c in cams)
            return read_panoptic(path, camera_type="hd" if has_type else None)
        raise CalibrationError(
            f"{path}: a JSON file that is neither an mhhi-calibration (key 'format') nor a Panoptic "
            f"calibration (a 'cameras' list with 'K' and 'distCoef' per camera)"
        )
    raise CalibrationError(f"{path}: unknown calibration file type {path.suffix!r}; {accepted}")


# --------------------------------------------------------------------------- suite JSON


def write_json(rig: Rig, path: str | os.PathLike) -> Path:
    """Write ``{"format": "mhhi-calibration", "version": 1, **rig.to_dict()}`` atomically."""
    return write_json_atomic(path, {"format": MHHI_FORMAT, "version": MHHI_VERSION, **rig.to_dict()})


def read_json(path: str | os.PathLike) -> Rig:
    """Read a file written by :func:`write_json` (checks the format header)."""
    path = Path(path)
    data = _load_json(path)
    if not isinstance(data, dict):
        raise CalibrationError(f"{path}: expected a JSON object, got {type(data).__name__}")
    if data.get("format") != MHHI_FORMAT:
        raise CalibrationError(f"{path}: 'format' is {data.get('format')!r}, expected {MHHI_FORMAT!r}")
    if data.get("version") != MHHI_VERSION:
        raise CalibrationError(f"{path}: 'version' is {data.get('version')!r}, expected {MHHI_VERSION}")
    body = {k: v for k, v in data.items() if k not in ("format", "version")}
    extra = sorted(set(body) - {"cameras"})
    if extra:
        raise CalibrationError(f"{path}: unexpected keys {extra}; expected 'format', 'version', 'cameras'")
    try:
        return Rig.from_dict(body, where=str(path))
    except CalibrationError:
        raise
    except ValueError as exc:
        raise CalibrationError(str(exc)) from exc


__all__ = [
    "CalibrationError",
    "CalibrationFileNotFoundError",
    "EXTRI_NAME",
    "INTRI_NAME",
    "PANOPTIC_TO_WORLD",
    "PANOPTIC_UNIT_M",
    "POSE2SIM_NON_CAMERA_TABLES",
    "easymocap_yaml",
    "panoptic_dict",
    "pose2sim_toml",
    "read_easymocap",
    "read_json",
    "read_panoptic",
    "read_pose2sim",
    "read_rig",
    "write_easymocap",
    "write_json",
    "write_panoptic",
    "write_pose2sim",
]
