"""minimize is scipy's, imported without the rest of scipy.optimize, and the package
imported later in the same process is whole."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
from mlncla.learning.scipy_minimize import scipy_minimize
minimize = scipy_minimize()
print("scipy.optimize" in sys.modules, "scipy.optimize._linprog" in sys.modules)
found = minimize(lambda x: ((x - 3.0) ** 2).sum(), [0.0, 1.0], method="L-BFGS-B")
print([round(float(v), 6) for v in found.x])
import scipy.optimize
print(scipy.optimize.minimize is minimize, callable(scipy.optimize.linprog))
"""


def test_minimize_alone_then_the_whole_package() -> None:
    run = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
    assert run.stdout.split("\n")[:3] == ["False False", "[3.0, 3.0]", "True True"]


def test_an_already_loaded_package_is_used_as_it_is() -> None:
    import scipy.optimize

    from mlncla.learning.scipy_minimize import scipy_minimize

    assert scipy_minimize() is scipy.optimize.minimize
