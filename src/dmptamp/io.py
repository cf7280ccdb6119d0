"""Small file helpers shared by every writer: atomic writes, JSON, the per-user cache."""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TypeAlias

import numpy as np

from dmptamp.errors import InputError

# What the JSON files and the `to_json()` of results hold (read-only views, so that a list[str] or a
# dict[str, float] is one too).
JSONValue: TypeAlias = "str | int | float | bool | None | Sequence[JSONValue] | Mapping[str, JSONValue]"
JSONObject: TypeAlias = "dict[str, JSONValue]"


MAX_INPUT_BYTES = 16 << 20   # a task, PDDL, TOML or JSON file dmptamp reads: 16 MiB (the largest shipped is 2 KiB)


def read_bytes(path: str | Path, what: str, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The content of the regular file `path` (`what` names it in errors), at most `limit` bytes: a FIFO, a
    device (/dev/zero), a folder or a larger file is one InputError, before anything is read or parsed."""
    path = Path(path)
    named = f"{what} {path}" if what else str(path)
    try:
        info = path.stat()
    except OSError as exc:
        raise InputError(f"cannot read {named}: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{named} is not a regular file (a folder, a pipe or a device); give a file")
    if info.st_size > limit:
        raise InputError(f"{named} is {info.st_size:,} bytes, more than the {limit:,} dmptamp reads; "
                         "is it the right file?")
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as exc:
        raise InputError(f"cannot read {named}: {exc.strerror}") from None
    if len(data) > limit:   # it grew since
        raise InputError(f"{named} is more than the {limit:,} bytes dmptamp reads")
    return data


UNPARSABLE = (ValueError, RecursionError)   # what json and tomllib raise on any text (syntax, nesting, 4,300+ digits)


def why_unparsable(exc: BaseException) -> str:
    """The reason a text was refused, in a few words (a RecursionError says only "maximum recursion depth", and
    an integer of too many digits points to an interpreter setting)."""
    if isinstance(exc, RecursionError):
        return "its values are nested too deeply"
    return "a number in it has more than 4,300 digits" if "integer string conversion" in str(exc) else str(exc)


def read_text(path: str | Path, what: str, limit: int = MAX_INPUT_BYTES) -> str:
    """`read_bytes` as UTF-8 text (a byte order mark some editors write first left out); InputError for a file
    that is not."""
    try:
        return read_bytes(path, what, limit).decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{what + ' ' if what else ''}{path} is not a text file (expected UTF-8)") from None


def cache_dir() -> Path:
    """Per-user cache: $DMPTAMP_CACHE, else $XDG_CACHE_HOME/dmptamp, else ~/.cache/dmptamp."""
    if os.environ.get("DMPTAMP_CACHE"):
        return Path(os.environ["DMPTAMP_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "dmptamp"


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary file beside `path` to write; it replaces `path` only if the block ends normally.

    Either the old file stays untouched or the new one is complete; never a half-written file.  Only a
    regular file is replaced: a link, a device or a folder at `path` is refused (InputError).
    `suffix` keeps the extension for writers that choose the format by it (an MP4 encoder).
    """
    path = Path(path)
    check_replaceable(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise InputError(f"cannot write {path}: {exc.strerror}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give what a plain open() would
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"cannot write {path}: {exc.strerror}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Call `write(tmp)` on a temporary file beside `path`, then rename it over `path` (`atomic_path`)."""
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_replaceable(path: Path) -> None:
    """InputError unless `path` is absent or a regular file (not a link, a device, a FIFO or a folder)."""
    if path.is_symlink() or (path.exists() and not path.is_file()):
        what = "a link" if path.is_symlink() else "a folder" if path.is_dir() else "not a regular file"
        raise InputError(f"cannot write {path}: it is {what}, which dmptamp does not replace; give another path")


def _is_json(head: bytes) -> bool:
    return head.removeprefix(b"\xef\xbb\xbf").lstrip()[:1] in (b"{", b"[")   # a byte order mark first, as read


def _is_video(head: bytes) -> bool:
    return head[4:8] == b"ftyp"   # an MP4's first box


KINDS: dict[str, Callable[[bytes], bool]] = {"JSON": _is_json, "video": _is_video}


def check_holds(path: str | Path, kind: str, what: str) -> None:
    """InputError when `path` holds a file that is not a `kind` ("JSON" or "video"): an output of that kind does
    not replace a policy or a recording given by mistake (`--json policy.npz`)."""
    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        return
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError:   # unreadable (write-only): the write itself says whether it can replace it
        return
    if not KINDS[kind](head):
        raise InputError(f"{what} {path} holds something other than {kind} (a policy, a recording?); dmptamp does "
                         "not replace it: give another path")


def check_distinct(named: Sequence[tuple[str, str, str | Path]]) -> None:
    """InputError when an output is the file of an input or of another output: `named` holds (kind "input" or
    "output", the option's label, its path) in order (`--json t.toml --task t.toml`, a video that the JSON
    would overwrite)."""
    seen: dict[str, tuple[str, str]] = {}
    for kind, label, value in named:
        where = os.path.realpath(value)
        if where in seen and "output" in (kind, seen[where][0]):
            raise InputError(f"{label} {value} is also the file of {seen[where][1]}: it would be overwritten; give "
                             "another path")
        seen.setdefault(where, (kind, label))


def _file_above(path: Path) -> Path | None:
    """The nearest folder of `path` that exists and is a file (nothing can be written under it), or None."""
    return next((p for p in path.parents if p.exists() and not p.is_dir()), None)


def check_folder(path: str | Path, what: str = "") -> Path:
    """Fail early, before long work, when `path` cannot be a folder to write into (made if missing)."""
    path = Path(path)
    named = f"{what} {path}" if what else str(path)
    file = path if path.exists() and not path.is_dir() else _file_above(path)
    if file is not None:
        raise InputError(f"cannot write into {named}: {file} is a file, not a folder; give a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot write into {named}: {exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise InputError(f"cannot write into {named}: permission denied")
    return path


def check_writable(path: str | Path) -> Path:
    """Fail early, before long work, when `path` cannot be written."""
    path = Path(path)
    if not path.is_dir():
        check_replaceable(path)
    file = _file_above(path)
    if file is not None:
        raise InputError(f"cannot write {path}: {file} is a file, not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot write {path}: {exc.strerror}") from None
    if path.is_dir() or not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InputError(f"cannot write {path}: {'it is a directory' if path.is_dir() else 'permission denied'}")
    return path


def write_json(path: str | Path, data: JSONValue) -> Path:
    return write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def write_text(path: str | Path, text: str) -> Path:
    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return atomic_write(path, write)


def check_npz_sizes(path: str | Path) -> None:
    """ValueError (or `zipfile.BadZipFile`) when an array of the NPZ archive declares more data than it holds: a
    corrupt or crafted header would make `np.load` try to allocate it (16 TB, say)."""
    with zipfile.ZipFile(path) as archive:
        for member in archive.infolist():
            with archive.open(member) as stream:
                version = np.lib.format.read_magic(stream)
                read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                               else np.lib.format.read_array_header_2_0)
                shape, _, dtype = read_header(stream)
                declared = math.prod(shape) * dtype.itemsize
                if declared > member.file_size:
                    raise ValueError(f"array {member.filename} declares {declared:,} bytes but holds "
                                     f"{member.file_size:,}")
