"""Argument types shared by the subcommands."""

from __future__ import annotations

__all__ = ["predicate_list"]


def predicate_list(text: str) -> list[str]:
    """``"Smokes, Cancer"`` -> ``["Smokes", "Cancer"]`` (for ``-q/--query``)."""
    return [name.strip() for name in text.split(",") if name.strip()]
