"""The compilation helpers of jit.py."""

from __future__ import annotations

import numpy as np
from numba import njit

from pronk_ros.core.jit import unmanaged_view


@njit
def _fill(base: np.ndarray) -> float:
    vector = unmanaged_view(base, 1, 2)
    matrix = unmanaged_view(base, 3, (2, 3))
    vector[:] = 7.0
    for i in range(2):
        for j in range(3):
            matrix[i, j] = 10.0 * i + j
    return float(vector[1] + matrix[1, 2])


def test_an_unmanaged_view_reads_and_writes_its_base_from_the_offset_in_c_order() -> None:
    base = np.zeros(10)
    assert _fill(base) == 19.0
    np.testing.assert_array_equal(base, [0.0, 7.0, 7.0, 0.0, 1.0, 2.0, 10.0, 11.0, 12.0, 0.0])
