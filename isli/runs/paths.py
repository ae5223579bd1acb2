"""How a path is written down: in a record, so that a copied or committed record names no folder of the machine that
wrote it, and in a printed command, so that the user can type it as shown."""
from __future__ import annotations

import os
from pathlib import Path


def portable_path(path: str | Path | None, root: str | Path) -> str | None:
    """`path` relative to `root` where it lies inside, else absolute: how a record stores a path (a copied or
    committed record names no folder of the machine that wrote it) and how a printed command names one."""
    if path is None:
        return None
    path, root = Path(os.path.abspath(path)), Path(os.path.abspath(root))  # `..` normalised before comparing
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path)


def shown_path(path: str | Path) -> Path:
    """`path` as a user types it from the working directory."""
    return Path(portable_path(path, Path.cwd()))
