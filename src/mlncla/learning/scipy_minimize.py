"""``scipy.optimize.minimize`` without the rest of ``scipy.optimize``.

``import scipy.optimize`` runs the package's ``__init__``, which imports every solver it
has (linear programming, global optimisers, root finding) and with them scipy.fft,
scipy.special and more: 0.3 s of CPU in every ``mlncla learn -g`` process, where the
learning itself takes 0.1 s. ``minimize`` lives in ``scipy.optimize._minimize``, which
imports only the local minimisers. This module imports that module under a placeholder
package object (the package's directory without its ``__init__`` run), then removes the
placeholder, so a later ``import scipy.optimize`` anywhere in the process runs the real
``__init__`` (reusing the submodules loaded here) and gets the whole package. If
``scipy.optimize`` is loaded already, or scipy is laid out otherwise, it is the usual
import.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["scipy_minimize"]

log = logging.getLogger(__name__)

_PACKAGE = "scipy.optimize"


def _minimize_alone() -> Callable[..., Any]:
    import scipy

    folder = Path(scipy.__file__).parent / "optimize"
    spec = importlib.util.spec_from_file_location(
        _PACKAGE, folder / "__init__.py", submodule_search_locations=[str(folder)]
    )
    if spec is None:
        raise ImportError(f"no {_PACKAGE} package at {folder}")
    placeholder = importlib.util.module_from_spec(spec)
    sys.modules[_PACKAGE] = placeholder
    try:
        module = importlib.import_module(f"{_PACKAGE}._minimize")
    finally:
        # The placeholder's __init__ never ran: it must not stand for the package.
        if sys.modules.get(_PACKAGE) is placeholder:
            del sys.modules[_PACKAGE]
        # (scipy.__dict__, not getattr: scipy's module __getattr__ would import the
        # package whole)
        if vars(scipy).get("optimize") is placeholder:
            delattr(scipy, "optimize")
    minimize: Callable[..., Any] = module.minimize
    return minimize


def scipy_minimize() -> Callable[..., Any]:
    """``scipy.optimize.minimize`` (the same function), imported as cheaply as it can be.

    >>> from scipy.optimize import minimize
    >>> scipy_minimize() is minimize
    True
    """
    loaded = sys.modules.get(_PACKAGE)
    if loaded is None:
        try:
            return _minimize_alone()
        except Exception as error:  # another scipy layout: the usual import below
            log.debug("importing scipy.optimize whole: %s", error)
    from scipy.optimize import minimize as whole

    found: Callable[..., Any] = whole
    return found
