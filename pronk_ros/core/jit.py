"""The numba compilation options of every kernel of the core, typed so mypy checks the kernels.

Kernels are compiled with ``@njit(**JIT)``: cached on disk next to the sources, NumPy's error
model (no ZeroDivisionError checks inside the kernels), and the GIL released.
"""

from __future__ import annotations

from typing import Any, Literal, TypedDict

from numba import njit, types
from numba.extending import intrinsic
from numba.np.numpy_support import carray


class JitOptions(TypedDict):
    """The keyword options of `numba.njit` the core uses."""

    cache: bool
    error_model: Literal["python", "numpy"]
    nogil: bool


JIT: JitOptions = {"cache": True, "error_model": "numpy", "nogil": True}


def _element_pointer_typer(typingctx: Any, array: Any, offset: Any) -> Any:
    """A pointer to array's element offset (flat, C order)."""
    if not isinstance(array, types.Array):
        return None
    pointer: Any = types.CPointer
    sig = pointer(array.dtype)(array, types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        return builder.gep(data, [args[1]])

    return sig, codegen


_element_pointer: Any = intrinsic(_element_pointer_typer)


@njit(inline="always", **JIT)
def unmanaged_view(base: Any, offset: int, shape: Any) -> Any:
    """A C-order view of base's elements from offset on, with no reference count: passing it to
    a compiled function costs no atomic reference-count update (an array that owns or views
    memory costs two per array argument per call). The caller must keep base alive for as long
    as the view is used (e.g. base is an argument of the function that uses the view)."""
    return carray(_element_pointer(base, offset), shape)
