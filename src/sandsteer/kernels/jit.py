"""The one place that sets how sandsteer's kernels are compiled.

Every kernel is decorated with :func:`jit` (or, the wheel-force kernel, :func:`jit_fused`); no
kernel repeats Numba keyword arguments. ``cache=True`` keeps compiled machine code next to the
sources, so a CLI call pays the compilation once per installation rather than once per
process. Setting the standard ``NUMBA_DISABLE_JIT=1`` runs every kernel as plain Python
(tooling only: same physics).
"""

import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic, overload

#: Options shared by every compiled kernel. ``fastmath`` stays off so that results are
#: bit-reproducible and comparable to the NumPy reference at 1e-9 relative.
JIT_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: The wheel-force kernel's options: those of :data:`JIT_OPTIONS` with floating-point
#: contraction allowed, so that a product followed by a sum may become one fused multiply-add
#: (one rounding instead of two). Which pairs fuse is decided once, at compilation: the same
#: machine code gives the same bits on every run and in every worker process. No other
#: fast-math flag (no reassociation, no approximate functions), so the order of every sum is
#: the one written. Results agree with the unfused NumPy reference to rounding, not bit for bit.
JIT_FUSED_OPTIONS = dict(JIT_OPTIONS, fastmath={"contract"})


def jit(function):
    """Compile ``function`` with :data:`JIT_OPTIONS`."""
    return njit(**JIT_OPTIONS)(function)


def jit_fused(function):
    """Compile ``function`` with :data:`JIT_FUSED_OPTIONS` (functions it inlines included)."""
    return njit(**JIT_FUSED_OPTIONS)(function)


def jit_inline(function):
    """Compile a small helper that is inlined into its callers at Numba's IR level: a real
    call would pass (and reference-count) every array argument on every triangle. Inlined, it
    takes the options of the kernel it is inlined into."""
    return njit(inline="always", **JIT_OPTIONS)(function)


def stack_empty(size):
    """An uninitialised float64 array of ``size`` (a compile-time constant) elements. Compiled,
    it lives on the calling kernel's stack, so that a kernel called thousands of times a second
    allocates nothing; as plain Python (NUMBA_DISABLE_JIT) it is ``np.empty``."""
    return np.empty(size)


@intrinsic
def _stack_doubles(typingctx, size):
    """A pointer to ``size`` float64 on the stack of the function being compiled."""
    if not isinstance(size, types.IntegerLiteral):
        return None

    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64), size=size.literal_value)

    return types.CPointer(types.float64)(size), codegen


@overload(stack_empty)
def _stack_empty_compiled(size):
    def impl(size):
        return carray(_stack_doubles(size), (size,))

    return impl
