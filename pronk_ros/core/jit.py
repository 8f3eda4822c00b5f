"""The numba compilation options of every kernel of the core, typed so mypy checks the kernels.

Kernels are compiled with ``@njit(**JIT)``: cached on disk next to the sources, NumPy's error
model (no ZeroDivisionError checks inside the kernels), and the GIL released.
"""

from __future__ import annotations

from typing import Literal, TypedDict


class JitOptions(TypedDict):
    """The keyword options of `numba.njit` the core uses."""

    cache: bool
    error_model: Literal["python", "numpy"]
    nogil: bool


JIT: JitOptions = {"cache": True, "error_model": "numpy", "nogil": True}
