"""Files written atomically: a reader sees the old file or the new one, never half of one.

Everything goes to a temporary file beside the target (same directory, so the same
file system), is flushed to disk, and is then renamed over the target with
`os.replace`.  A crash or Ctrl-C leaves at most a ``.NAME.PID.tmp`` leftover, which
`remove_leftovers` clears.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

TMP_SUFFIX = ".tmp"


def _tmp_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}{TMP_SUFFIX}")


@contextmanager
def atomic_path(path: str | os.PathLike[str], *, fsync: bool = True) -> Iterator[Path]:
    """A temporary path to write ``path`` through; renamed over it when the block ends.

    For writers that want a file name (pyarrow, plotly).  On an error inside the block
    the temporary file is removed and ``path`` is left as it was.

    Args:
        path: The file to (re)place.
        fsync: Flush the file to disk before the rename.
    """
    target = Path(path)
    tmp = _tmp_path(target)
    try:
        yield tmp
        if fsync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, target)
    except BaseException:
        with suppress(OSError):
            tmp.unlink()
        raise


def write_atomic(path: str | os.PathLike[str], data: str | bytes, *, fsync: bool = True) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; returns the path."""
    target = Path(path)
    with atomic_path(target, fsync=fsync) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
    return target


def write_json_atomic(path: str | os.PathLike[str], data: Any, *, indent: int | None = 1,
                      fsync: bool = True) -> Path:
    """``data`` as JSON, atomically; NaN and infinities are refused (they are not JSON).

    Raises:
        ValueError: ``data`` holds a NaN or an infinity.
    """
    text = json.dumps(data, indent=indent, allow_nan=False, ensure_ascii=False)
    return write_atomic(path, text + "\n", fsync=fsync)


def remove_leftovers(directory: str | os.PathLike[str]) -> int:
    """Delete the temporary files interrupted atomic writes left in ``directory``; returns how many."""
    d = Path(directory)
    n = 0
    if d.is_dir():
        for tmp in d.glob(f".*{TMP_SUFFIX}"):
            with suppress(OSError):
                tmp.unlink()
                n += 1
    return n
