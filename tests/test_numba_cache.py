"""The stale-numba-cache guard run on ``import workbench`` (`workbench._numba_cache`)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from workbench import _numba_cache as guard


def _package(root: Path) -> dict[str, Path]:
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "__init__.py").write_text("X = 1\n")
    (root / "sub" / "kernel.py").write_text("def f():\n    return 1\n")
    files = {
        "nbi": root / "sub" / "__pycache__" / "kernel.f-1.py311.nbi",
        "nbc": root / "sub" / "__pycache__" / "kernel.f-1.py311.1.nbc",
        "pyc": root / "sub" / "__pycache__" / "kernel.cpython-311.pyc",
        "top": root / "__pycache__" / "__init__.g-3.py311.nbi",
    }
    for p in files.values():
        p.write_bytes(b"cache")
    return files


def _recache(files: dict[str, Path]) -> None:
    for p in files.values():
        p.write_bytes(b"cache")


def test_clears_numba_files_only_when_a_source_changes(tmp_path: Path) -> None:
    files = _package(tmp_path)
    stamp = tmp_path / "__pycache__" / guard.STAMP_NAME
    assert guard.check(str(tmp_path)) is True  # no stamp yet: clear
    assert stamp.exists()
    assert not files["nbi"].exists() and not files["nbc"].exists() and not files["top"].exists()
    assert files["pyc"].exists()  # only numba's files go
    _recache(files)
    assert guard.check(str(tmp_path)) is False  # unchanged sources keep the cache
    assert all(p.exists() for p in files.values())
    # editing a helper in *another* file than the cached kernel's must clear it too
    (tmp_path / "__init__.py").write_text("X = 2\n")
    assert guard.check(str(tmp_path)) is True
    assert not files["nbi"].exists()
    _recache(files)
    assert guard.check(str(tmp_path)) is False
    # a new module counts as a change
    (tmp_path / "sub" / "extra.py").write_text("")
    assert guard.check(str(tmp_path)) is True


def test_digest_depends_on_content_and_names(tmp_path: Path) -> None:
    _package(tmp_path)
    d0, dirs = guard.source_digest(str(tmp_path))
    assert sorted(dirs) == sorted([str(tmp_path), str(tmp_path / "sub")])
    (tmp_path / "sub" / "kernel.py").rename(tmp_path / "sub" / "kernel2.py")
    d1, _ = guard.source_digest(str(tmp_path))
    assert d1 != d0
    # cache and hidden directories are not sources
    (tmp_path / "sub" / "__pycache__" / "junk.py").write_text("x")
    (tmp_path / ".hidden").mkdir()
    (tmp_path / ".hidden" / "y.py").write_text("y")
    assert guard.source_digest(str(tmp_path))[0] == d1


def test_clears_a_numba_cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    _package(pkg)
    cache = tmp_path / "numba_cache"
    src = str(pkg / "sub")
    # numba's UserProvidedCacheLocator layout: <CACHE_DIR>/<dirname>_<sha1(abs dir)>
    sub = cache / ("sub_" + hashlib.sha1(src.encode()).hexdigest())
    sub.mkdir(parents=True)
    (sub / "kernel.f-1.py311.nbi").write_bytes(b"x")
    (sub / "unrelated.txt").write_bytes(b"x")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert guard.check(str(pkg)) is True
    assert not (sub / "kernel.f-1.py311.nbi").exists()
    assert (sub / "unrelated.txt").exists()


def test_never_raises(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert guard.check(str(tmp_path / "missing")) in (True, False)
    files = _package(tmp_path)

    def denied(*args: object, **kwargs: object) -> None:
        raise PermissionError("read-only install")

    # a read-only tree: nothing can be deleted or stamped, and the import still works
    monkeypatch.setattr(os, "remove", denied)
    monkeypatch.setattr(os, "replace", denied)
    monkeypatch.setattr(os, "makedirs", denied)
    assert guard.check(str(tmp_path)) is True
    assert files["nbi"].exists()
    monkeypatch.undo()

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("anything at all")

    monkeypatch.setattr(guard, "source_digest", broken)
    assert guard.check(str(tmp_path)) is False


def test_the_package_is_stamped() -> None:
    # importing workbench ran the guard on the real package, so a second check is a no-op
    # (unless the tree is read-only, in which case there may be no stamp at all)
    stamp = Path(guard.__file__).parent / "__pycache__" / guard.STAMP_NAME
    if stamp.exists():
        assert stamp.read_text().strip() == guard.source_digest()[0]
        assert guard.check() is False
