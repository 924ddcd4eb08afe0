"""Where the package's own data files live: the shipped presets and the report page.

They are package data (``workbench/presets/``, ``workbench/static/``), found through
`importlib.resources`, so an installed wheel finds them from any working directory.
The repository's top-level ``presets/`` and ``static/`` are links to these folders.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def package_dir(name: str) -> Path:
    """The folder ``name`` inside the installed ``workbench`` package, as a filesystem path.

    Args:
        name: A data folder of the package, e.g. ``"presets"`` or ``"static"``.

    Returns:
        Its path (it may not exist if the installation is broken).

    Raises:
        RuntimeError: The package is imported from an archive (zipimport), where data
            folders have no filesystem path.
    """
    root = files("workbench") / name
    if not isinstance(root, Path):
        raise RuntimeError(f"workbench's data folder {name!r} is not on the filesystem ({root!r}); "
                           "install the package unzipped (pip install does)")
    return root
