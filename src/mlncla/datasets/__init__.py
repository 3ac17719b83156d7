"""Bundled datasets. ``zhu2014`` is a documented *reconstruction* of the affordance KB of
Zhu, Fathi & Fei-Fei (ECCV 2014); see ``zhu2014/README.md`` for every column's provenance.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["dataset_path"]


def dataset_path(name: str) -> Path:
    """Folder of a bundled dataset, e.g. ``dataset_path("zhu2014") / "affordance.mln"``.

    Raises
    ------
    KeyError
        If no dataset of that name is bundled (the message lists the valid names).
    """
    root = resources.files(__package__)
    names = sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith("_"))
    if name not in names:
        raise KeyError(f"no bundled dataset {name!r}; valid names: {', '.join(names)}")
    return Path(str(root / name))
