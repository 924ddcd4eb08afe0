"""numba's on-disk cache for the workbench's kernels, stamped with a digest of the whole package.

numba's ``cache=True`` re-validates a compiled kernel only against its *own* source file,
but the workbench's kernels inline helpers and freeze global constants (packed-parameter
indices) from other modules: after an edit of, say, `workbench.control.attitude`, the
cached flight kernel would keep running the old code.

`register` puts cache locators at the front of numba's list that apply only to functions
whose source file lies under the package folder.  They keep numba's own folders (the
``NUMBA_CACHE_DIR`` folder when that is set, else the ``__pycache__`` beside the source,
else numba's user-wide cache) but stamp every index with a digest of all
``workbench/**/*.py`` instead of the one file.  numba treats an index whose stamp differs
as empty and overwrites it with the next compile, so an edit anywhere in the package
recompiles the kernels once, and nothing is ever deleted.  Functions outside the package
(the user's own) keep numba's default behaviour.
"""

from __future__ import annotations

import functools
import os
from typing import Any

try:  # the C module directly: hashlib's import pulls in OpenSSL (~2.5 ms)
    from _blake2 import blake2b
except ImportError:  # pragma: no cover - other Python builds
    from hashlib import blake2b

PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))
"""The installed ``workbench`` package folder."""


def _source_files(root: str) -> list[str]:
    out: list[str] = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
        out.extend(os.path.join(dirpath, f) for f in sorted(filenames) if f.endswith(".py"))
    return out


@functools.cache
def source_digest(root: str = PACKAGE_DIR) -> str:
    """Hex digest of the names and bytes of every ``*.py`` under ``root``.

    Computed once per process and root: the kernels a process compiles come from the
    sources it imported, so a later edit must not change the stamp it writes.

    Args:
        root: Package folder.

    Returns:
        32 hex digits (blake2b-128).
    """
    h = blake2b(digest_size=16)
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
    return h.hexdigest()


def _inside(path: str, root: str) -> bool:
    try:
        return os.path.commonpath([os.path.abspath(path), root]) == root
    except ValueError:  # different drives
        return False


def _numba(name: str) -> Any:
    """A class of ``numba.core.caching`` (numba < 0.61 spells the names with a leading ``_``)."""
    from numba.core import caching

    return getattr(caching, name, None) or getattr(caching, "_" + name)


def _locators_for(root: str) -> list[type]:
    """numba cache locators that serve only sources under ``root``, stamped by its digest."""

    class _PackageStamp:
        _package_root = root

        def get_source_stamp(self) -> Any:
            return ("workbench-package-digest", source_digest(self._package_root))

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not _inside(py_file, cls._package_root):
                return None
            return super().from_function(py_func, py_file)  # type: ignore[misc]

    bases = [_numba(n) for n in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")]
    return [type(f"Package{base.__name__}", (_PackageStamp, base), {}) for base in bases]


def register(root: str = PACKAGE_DIR) -> None:
    """Make numba stamp the cache of every kernel under ``root`` with the package digest.

    Idempotent.  Must run before the kernels are decorated (numba picks a function's
    locator when ``@njit(cache=True)`` runs); ``workbench/__init__.py`` calls it.

    Args:
        root: Package folder (default: the ``workbench`` package).
    """
    root = os.path.abspath(root)
    classes = _numba("CacheImpl")._locator_classes
    if any(getattr(c, "_package_root", None) == root for c in classes):
        return
    classes[:0] = _locators_for(root)
