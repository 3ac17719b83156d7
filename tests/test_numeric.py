"""unique_integers is np.unique for integer arrays (its naive twin)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mlncla.numeric import unique_integers


@given(st.lists(st.integers(-(2**62), 2**62), max_size=50))
def test_unique_integers_is_numpy_s_unique(values: list[int]) -> None:
    found = unique_integers(np.array(values, dtype=np.int64))
    assert found.dtype == np.int64
    assert found.tolist() == np.unique(np.array(values, dtype=np.int64)).tolist()


def test_unique_integers_of_other_shapes() -> None:
    assert unique_integers(np.array([[3, 1], [1, 3]])).tolist() == [1, 3]
    assert unique_integers(np.zeros(0, dtype=np.int32)).tolist() == []
    assert unique_integers(np.array([7], dtype=np.int8)).tolist() == [7]
