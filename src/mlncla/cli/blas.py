"""One OpenBLAS thread for every command, set before numpy is imported.

mlncla's matrices are small (learning's Hessians and count matrices, a tempering ladder's
scores; elimination and the samplers do not call BLAS), and more BLAS threads only spin:
OpenBLAS starting its threads is a third of ``import numpy``'s CPU on 2 cores (0.28 s
against 0.17 s with one thread). threadpoolctl can lower the count only once OpenBLAS has
started them (numpy's copy at import, scipy's own copy when the optimizer imports it);
started with ``OPENBLAS_NUM_THREADS=1`` instead, neither starts any, and learning needs no
threadpoolctl at all (``mlncla learn``: one thread by default, ``--blas-threads 1``;
:mod:`mlncla.learning.threads`). ``learn -g`` on the affordance model costs 0.56-0.62 s of
CPU instead of 0.63-0.81 s (2 cores, loaded), with the same learned weights. Only when the
process is the command (its ``main`` entered as the console script), the user has not set
``OPENBLAS_NUM_THREADS`` and no other count is asked for on the command line.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

__all__ = ["pin_openblas", "pinned_openblas"]

VARIABLE = "OPENBLAS_NUM_THREADS"
FLAG = "--blas-threads"
_pinned = False


def pin_openblas(argv: Sequence[str]) -> bool:
    """Set ``OPENBLAS_NUM_THREADS=1`` if numpy is not imported yet, the variable is not set
    and ``argv`` asks for no BLAS thread count other than 1; whether it was set.

    An argument that argparse could read as the flag (an abbreviation of it too) with any
    other value, or whose value is not seen, leaves the environment alone.
    """
    global _pinned
    if VARIABLE in os.environ or "numpy" in sys.modules:
        return False
    for index, argument in enumerate(argv):
        name, equals, value = argument.partition("=")
        if len(name) > 2 and FLAG.startswith(name):
            if not equals:
                value = argv[index + 1] if index + 1 < len(argv) else ""
            if value.strip() != "1":
                return False
    os.environ[VARIABLE] = "1"
    _pinned = True
    return True


def pinned_openblas() -> bool:
    """Whether :func:`pin_openblas` set the variable and numpy's BLAS is OpenBLAS (which
    read it): BLAS then runs one thread without threadpoolctl."""
    if not _pinned:
        return False
    import numpy as np

    try:
        name = str(np.__config__.CONFIG["Build Dependencies"]["blas"]["name"])
    except (AttributeError, KeyError, TypeError):  # another numpy: not known to be OpenBLAS
        return False
    return "openblas" in name.lower()
