"""Recordings in the formats robot-learning users exchange, read (and written) as `Recording`s.

The format follows from the path; every file is checked before it is trusted (size, shapes, types, finite
values, increasing time: `Recording`), and whatever is missing is named in a one-line InputError.

=================  ===========================================================================================
``*.csv``          a header row naming the columns ``t`` (s), ``x``, ``y``, ``z`` (m) and optionally ``gripper``
                   (0 open … 1 closed), in any order and case; other columns are ignored; one recording.
``*.npz``          arrays ``t`` (K,), ``pos`` (K, 3) and optionally ``gripper`` (K,); one recording.
``*.hdf5``/``.h5`` robomimic's layout: every group ``data/demo_<k>`` is one recording, with
                   ``obs/robot0_eef_pos`` (K, 3) the positions; the gripper from ``actions[:, -1]`` (robosuite:
                   −1 opens, +1 closes) where ``actions`` exists; time steps 1 / ``control_freq`` of the
                   ``env_args`` attribute of ``data`` (JSON, ``env_kwargs``), else 20 Hz.
LeRobot dataset    a folder with ``meta/info.json`` and ``data/chunk-*/episode_*.parquet`` (or one ``*.parquet``
                   file): every episode is one recording, with ``timestamp`` (s) and ``observation.state``,
                   whose entries named ``x``, ``y``, ``z`` (and ``gripper``) in ``info.json``'s
                   ``features["observation.state"]["names"]`` are used; without names the first three are
                   x, y, z and a fourth the gripper.
=================  ===========================================================================================
"""

from __future__ import annotations

import csv
import io as text_io
import json
import re
import zipfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.io import JSONObject, atomic_path, atomic_write, check_npz_sizes, read_text, write_json
from dmptamp.motion.recording import Recording

if TYPE_CHECKING:
    import h5py

MAX_RECORDING_BYTES = 256 << 20   # one recording file: 256 MiB (the test data's are a few KiB)
ROBOMIMIC_RATE = 20.0             # Hz: robosuite's default control frequency
FORMATS = "a .csv, .npz, .hdf5 (robomimic) or .parquet file, or a LeRobot dataset folder"


def read_recordings(path: str | Path) -> list[Recording]:
    """Every recording in `path` (the format by its name, see the module docstring)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if path.is_dir():
        return _lerobot(path)
    read = {".csv": _csv, ".npz": _npz, ".hdf5": _robomimic, ".h5": _robomimic, ".parquet": _parquet_file}.get(suffix)
    if read is None:
        raise InputError(f"demonstration {path}: unknown format {suffix or '(no extension)'}; give {FORMATS}")
    if not path.is_file():
        raise InputError(f"demonstration {path}: {'not a regular file' if path.exists() else 'no such file'}")
    size = path.stat().st_size
    if size > MAX_RECORDING_BYTES:
        raise InputError(f"demonstration {path} is {size:,} bytes, more than the {MAX_RECORDING_BYTES:,} dmptamp "
                         "reads; is it the right file?")
    return read(path)


def _columns(names: Sequence[str], path: Path) -> dict[str, int]:
    lower = [n.strip().lower() for n in names]
    missing = [c for c in ("t", "x", "y", "z") if c not in lower]
    if missing:
        raise InputError(f"demonstration {path}: its header {list(names)[:8]} lacks the column(s) "
                         f"{', '.join(missing)}; a CSV recording is comma-separated with the columns t, x, y, z (and "
                         "optionally gripper)")
    twice = sorted({c for c in lower if c in ("t", "x", "y", "z", "gripper") and lower.count(c) > 1})
    if twice:
        raise InputError(f"demonstration {path}: its header names the column(s) {', '.join(twice)} twice")
    return {c: lower.index(c) for c in ("t", "x", "y", "z", "gripper") if c in lower}


NUMBER = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*|\s*[-+]?(nan|inf)\s*", re.I)


def _csv(path: Path) -> list[Recording]:
    text = read_text(path, "demonstration", MAX_RECORDING_BYTES).removeprefix("\ufeff")
    try:
        rows = list(csv.reader(text_io.StringIO(text)))
    except csv.Error as exc:
        raise InputError(f"demonstration {path} is not a CSV file dmptamp reads ({exc})") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"demonstration {path} is empty; a CSV recording has a header t, x, y, z[, gripper]")
    cols = _columns(rows[0], path)
    values = np.empty((len(rows) - 1, len(cols)))
    for k, row in enumerate(rows[1:]):
        fields = [row[i] for i in cols.values()] if len(row) == len(rows[0]) else []
        if not fields or not all(NUMBER.fullmatch(f) for f in fields):
            raise InputError(f"demonstration {path}, line {k + 2}: {','.join(row)[:60]!r} is not a row of "
                             f"{len(rows[0])} numbers") from None
        values[k] = [float(f) for f in fields]
    at = {c: j for j, c in enumerate(cols)}
    grip = values[:, at["gripper"]] if "gripper" in at else None
    return [Recording(values[:, at["t"]], values[:, [at["x"], at["y"], at["z"]]], grip, str(path))]


def _npz(path: Path) -> list[Recording]:
    try:
        check_npz_sizes(path)
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if k in ("t", "pos", "gripper")}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(f"demonstration {path} is not a readable NPZ archive ({exc})") from None
    odd = [k for k, a in arrays.items() if a.dtype.kind not in "fiub"]
    if odd:
        raise InputError(f"demonstration {path}: array {odd[0]} holds {arrays[odd[0]].dtype}, not plain numbers "
                         "(seconds and metres as floats)")
    missing = [k for k in ("t", "pos") if k not in arrays]
    if missing:
        raise InputError(f"demonstration {path} lacks the array(s) {', '.join(missing)}; an NPZ recording holds "
                         "t (K,), pos (K, 3) and optionally gripper (K,)")
    return [Recording(arrays["t"], arrays["pos"], arrays.get("gripper"), str(path))]


def _robomimic(path: Path) -> list[Recording]:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return _robomimic_demos(f, path)
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:   # h5py's errors: links, layout
        raise InputError(f"demonstration {path} is not a readable HDF5 file ({str(exc)[:120]})") from None


def _robomimic_demos(f: h5py.File, path: Path) -> list[Recording]:
    import h5py

    data = f.get("data")
    if not isinstance(data, h5py.Group):
        raise InputError(f"demonstration {path} has no group 'data'; a robomimic file holds data/demo_<k>/obs/...")
    rate = _control_freq(data.attrs.get("env_args"), path)
    demos = sorted((k for k in data if k.startswith("demo_") and k[5:].isdigit()), key=lambda k: int(k[5:]))
    if not demos:
        raise InputError(f"demonstration {path}: 'data' holds no group demo_<k>")
    out = []
    for name in demos:
        pos = data.get(f"{name}/obs/robot0_eef_pos")
        if not isinstance(pos, h5py.Dataset):
            raise InputError(f"demonstration {path}: data/{name} lacks obs/robot0_eef_pos (the end effector's "
                             "positions, (K, 3))")
        positions = _dataset(pos, f"data/{name}/obs/robot0_eef_pos", path)
        actions = data.get(f"{name}/actions")
        grip = None
        if isinstance(actions, h5py.Dataset):
            signal = _dataset(actions, f"data/{name}/actions", path)
            if signal.ndim != 2 or positions.ndim < 1 or len(signal) != len(positions):
                raise InputError(f"demonstration {path}: data/{name}/actions has shape {signal.shape}, not one row "
                                 f"per position ({len(positions) if positions.ndim else 0}, D)")
            if not np.isfinite(signal[:, -1]).all():
                raise InputError(f"demonstration {path}: data/{name}/actions' gripper column holds NaN or inf")
            grip = (signal[:, -1] > 0.0).astype(float)
        out.append(Recording(np.arange(len(positions)) / rate, positions, grip, f"{path} data/{name}"))
    return out


def _dataset(ds: h5py.Dataset, name: str, path: Path) -> FloatArray:
    if ds.dtype.kind not in "fiu" or ds.size > 10 * 10_000_000:
        raise InputError(f"demonstration {path}: {name} is not an array of numbers ({ds.dtype}, {ds.shape})")
    return np.asarray(ds[()], float)


def _control_freq(env_args: object, path: Path) -> float:
    if env_args is None:
        return ROBOMIMIC_RATE
    try:
        rate = json.loads(env_args if isinstance(env_args, (str, bytes)) else str(env_args))["env_kwargs"]
        rate = rate.get("control_freq", ROBOMIMIC_RATE)
        if isinstance(rate, bool) or not isinstance(rate, (int, float)):
            raise TypeError(rate)
        rate = float(rate)
    except (ValueError, TypeError, KeyError, AttributeError):
        raise InputError(f"demonstration {path}: data's env_args attribute is not robomimic's JSON with a numeric "
                         "env_kwargs.control_freq") from None
    if not 0.1 <= rate <= 100_000.0:
        raise InputError(f"demonstration {path}: control_freq {rate:g} Hz is no robot's")
    return rate


def _state_columns(names: object, width: int, path: Path) -> list[int]:
    """Indices of x, y, z (and the gripper) in observation.state: by name, else (no names) its first three (and
    fourth)."""
    if isinstance(names, dict):   # LeRobot also writes {"motors": [...]}
        names = next(iter(names.values()), None)
    if names is None:
        if width < 3:
            raise InputError(f"demonstration {path}: observation.state has {width} entries; it needs x, y, z")
        return list(range(min(width, 4)))
    if not (isinstance(names, list) and all(isinstance(n, str) for n in names) and len(names) == width):
        raise InputError(f"demonstration {path}: info.json's names of observation.state are not {width} strings")
    lower = [n.lower() for n in names]
    wanted = [c for c in ("x", "y", "z", "gripper") if c in lower]
    if wanted[:3] != ["x", "y", "z"] or any(lower.count(c) > 1 for c in wanted):
        raise InputError(f"demonstration {path}: observation.state's entries {names[:8]} do not name x, y, z once "
                         "each; dmptamp learns from end-effector positions in metres (a joint-space dataset needs "
                         "its forward kinematics first)")
    return [lower.index(c) for c in wanted]


def _lerobot(root: Path) -> list[Recording]:
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise InputError(f"demonstration {root} is a folder without meta/info.json; give {FORMATS}")
    try:
        info = json.loads(read_text(info_path, "LeRobot info"))
        names = info["features"]["observation.state"].get("names")
    except (ValueError, KeyError, TypeError, AttributeError):
        raise InputError(f"demonstration {info_path} is not a LeRobot info.json with "
                         "features['observation.state']") from None
    files = sorted((root / "data").glob("chunk-*/episode_*.parquet"))
    if not files:
        raise InputError(f"demonstration {root}: no data/chunk-*/episode_*.parquet")
    return [rec for f in files for rec in _parquet(f, names)]


def _parquet_file(path: Path) -> list[Recording]:
    return _parquet(path, None)


def _parquet(path: Path, names: object) -> list[Recording]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path, columns=None)
    except (OSError, pa.ArrowException) as exc:
        raise InputError(f"demonstration {path} is not a readable Parquet file ({exc})") from None
    missing = [c for c in ("timestamp", "observation.state") if c not in table.column_names]
    if missing:
        raise InputError(f"demonstration {path} lacks the column(s) {', '.join(missing)}; a LeRobot episode has "
                         "timestamp and observation.state")
    try:
        stamps = table.column("timestamp").to_numpy(zero_copy_only=False)
        if stamps.dtype.kind not in "fiu":
            raise TypeError(stamps.dtype)
        t = np.asarray(stamps, float)
        state = np.asarray(table.column("observation.state").to_pylist(), float)
    except (ValueError, TypeError, pa.ArrowException):
        raise InputError(f"demonstration {path}: timestamp (seconds) and observation.state must hold plain "
                         "numbers") from None
    if state.ndim != 2 or len(state) == 0:
        raise InputError(f"demonstration {path}: observation.state is not one list of numbers per row")
    cols = _state_columns(names, state.shape[1], path)
    episodes = (np.asarray(table.column("episode_index").to_numpy(zero_copy_only=False))
                if "episode_index" in table.column_names else np.zeros(len(t), int))
    out = []
    for e in dict.fromkeys(episodes.tolist()):
        rows = episodes == e
        grip = state[rows][:, cols[3]] if len(cols) > 3 else None
        out.append(Recording(t[rows], state[rows][:, cols[:3]], grip, f"{path} episode {e}"))
    return out


# -- writers: the same formats, for converting and for the tests' recordings ----------------------------------

def write_csv(path: str | Path, rec: Recording) -> Path:
    cols = [rec.t, *rec.pos.T] + ([rec.gripper] if rec.gripper is not None else [])
    header = "t,x,y,z" + (",gripper" if rec.gripper is not None else "")

    def write(tmp: Path) -> None:
        np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.9g")

    return atomic_write(path, write)


def write_npz(path: str | Path, rec: Recording) -> Path:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            if rec.gripper is None:
                np.savez(fh, t=rec.t, pos=rec.pos)
            else:
                np.savez(fh, t=rec.t, pos=rec.pos, gripper=rec.gripper)

    return atomic_write(path, write)


def write_robomimic(path: str | Path, recs: Iterable[Recording], rate: float) -> Path:
    """robomimic's layout at `rate` Hz (each recording's time stamps are taken as uniform at that rate)."""
    import h5py

    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            data = f.create_group("data")
            data.attrs["env_args"] = json.dumps({"env_name": "dmptamp", "env_kwargs": {"control_freq": rate}})
            for k, rec in enumerate(recs):
                demo = data.create_group(f"demo_{k}")
                demo.create_dataset("obs/robot0_eef_pos", data=rec.pos)
                if rec.gripper is not None:
                    actions = np.zeros((len(rec.t), 7))
                    actions[:, -1] = np.where(rec.gripper >= 0.5, 1.0, -1.0)
                    demo.create_dataset("actions", data=actions)

    return atomic_write(path, write)


def write_lerobot(root: str | Path, recs: Sequence[Recording], fps: float) -> Path:
    """A LeRobot dataset folder: meta/info.json and one Parquet file per episode."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    root = Path(root)
    names = ["x", "y", "z"] + (["gripper"] if recs[0].gripper is not None else [])
    info: JSONObject = {"codebase_version": "v2.1", "fps": fps, "total_episodes": len(recs),
            "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
            "features": {"observation.state": {"dtype": "float32", "shape": [len(names)], "names": names},
                         "timestamp": {"dtype": "float32", "shape": [1], "names": None}}}
    for e, rec in enumerate(recs):
        state = np.column_stack([rec.pos] + ([rec.gripper] if rec.gripper is not None else []))
        table = pa.table({"timestamp": pa.array(rec.t, pa.float64()),
                          "observation.state": pa.array(state.tolist(), pa.list_(pa.float64())),
                          "frame_index": pa.array(np.arange(len(rec.t))),
                          "episode_index": pa.array(np.full(len(rec.t), e))})
        with atomic_path(root / "data" / "chunk-000" / f"episode_{e:06d}.parquet") as tmp:
            pq.write_table(table, tmp)
    write_json(root / "meta" / "info.json", info)
    return root
