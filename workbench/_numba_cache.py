"""Guard against stale numba caches (run once from ``workbench/__init__.py``).

numba's ``cache=True`` re-validates a compiled kernel only against the modification
time and size of the kernel's *own* source file.  The workbench's kernels inline helpers
and freeze global constants (e.g. packed-parameter indices) from other modules, so after
editing, say, `workbench.control.attitude`, `workbench.mission.flight`'s cached kernel
would keep running the old code.

`check` hashes the bytes of every ``workbench/**/*.py`` (blake2b; a few ms) and compares
the digest with a stamp file, ``workbench/__pycache__/numba_source.stamp``.  When they
differ it deletes every ``*.nbi``/``*.nbc`` in the package's numba cache directories
(in-tree ``__pycache__``, and the ``NUMBA_CACHE_DIR`` and user-wide locations numba falls
back to) and writes the new stamp, so the kernels recompile once on first use.  It never
raises: on a read-only install or any other error it silently does nothing.
"""

from __future__ import annotations

import os

try:  # the C module directly: hashlib's import pulls in OpenSSL (~2.5 ms)
    from _blake2 import blake2b
except ImportError:  # pragma: no cover - other Python builds
    from hashlib import blake2b

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))
STAMP_NAME = "numba_source.stamp"
_CACHE_SUFFIXES = (".nbi", ".nbc")


def _source_files(root: str) -> list[str]:
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
        out.extend(os.path.join(dirpath, f) for f in sorted(filenames) if f.endswith(".py"))
    return out


def source_digest(root: str = _PACKAGE_DIR) -> tuple[str, list[str]]:
    """Hex digest of all ``*.py`` under ``root`` (names and bytes) and the package dirs seen.

    Args:
        root: Package directory.

    Returns:
        ``(digest, sorted list of directories holding source files)``.
    """
    h = blake2b(digest_size=16)
    dirs: set[str] = set()
    for path in _source_files(root):
        rel = os.path.relpath(path, root)
        try:
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError:
            data = b"<unreadable>"
        h.update(rel.encode("utf-8", "surrogateescape"))
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
        dirs.add(os.path.dirname(path))
    return h.hexdigest(), sorted(dirs)


def _numba_cache_dirs(src_dir: str) -> list[str]:
    """Directories where numba may keep cache files for sources in ``src_dir``.

    Mirrors numba's locators: in-tree ``__pycache__``; ``$NUMBA_CACHE_DIR/<dir>_<sha1>``;
    the user-wide ``~/.cache/numba/<dir>_<sha1>`` used when the tree is not writable.
    """
    import hashlib  # only when clearing

    out = [os.path.join(src_dir, "__pycache__")]
    sub = "_".join([os.path.split(src_dir)[-1], hashlib.sha1(src_dir.encode()).hexdigest()])
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        out.append(os.path.join(user, sub))
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    out.append(os.path.join(xdg, "numba", sub))
    return out


def _clear(dirs: list[str]) -> int:
    n = 0
    for d in dirs:
        for cache_dir in _numba_cache_dirs(d):
            try:
                names = os.listdir(cache_dir)
            except OSError:
                continue
            for name in names:
                if name.endswith(_CACHE_SUFFIXES):
                    try:
                        os.remove(os.path.join(cache_dir, name))
                        n += 1
                    except OSError:
                        pass
    return n


def check(root: str = _PACKAGE_DIR) -> bool:
    """Clear the numba cache if any source changed since the last stamp.

    Args:
        root: Package directory (default: this package).

    Returns:
        True if the sources changed (cache cleared, stamp rewritten as far as possible).
        Never raises.
    """
    try:
        digest, dirs = source_digest(root)
        stamp = os.path.join(root, "__pycache__", STAMP_NAME)
        try:
            with open(stamp, encoding="ascii") as fh:
                if fh.read().strip() == digest:
                    return False
        except (OSError, ValueError):
            pass
        _clear(dirs)
        tmp = f"{stamp}.{os.getpid()}.tmp"
        try:
            os.makedirs(os.path.dirname(stamp), exist_ok=True)
            with open(tmp, "w", encoding="ascii") as fh:
                fh.write(digest + "\n")
            os.replace(tmp, stamp)  # atomic: a concurrent import never reads half a stamp
        except OSError:
            try:
                os.remove(tmp)
            except OSError:
                pass
        return True
    except Exception:  # noqa: BLE001 - an import-time guard must never break the import
        return False
