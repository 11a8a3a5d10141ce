"""The compiler of the pair loops: numba's own pipeline, with every pointer argument marked `noalias`.

numba passes each array to a compiled function as its parts (data pointer, shape, strides); LLVM must assume
that a store through one data pointer may change what another points to. In the pair loops every store to a
sum (dv_i/dt, the velocity gradient, the correction matrix) would then force x_i, v_i, S_i, p_i ... to be
read again from memory for the next pair. The loops write only arrays that no other argument overlaps: the
derivatives (allocated for each evaluation), the stage arrays and the work buffers (the evaluation's own, kept
between list rebuilds: `mpisph.solver.local_solver.Evaluation`); the particle fields are only read. Saying so to LLVM (the `noalias` attribute, which numba sets for its own
parallel kernels but offers no `njit` option for) keeps those values in registers. LLVM then fuses some other
multiply-adds (the loops' `contract` flag allows it), so results differ from an aliasing build in the last bits
and only there (tests/test_loop_compiler.py); every rank runs the same code, so they stay identical on any rank
count. On the 33,371-particle bounce the pair loop runs 1.3-2x faster.
"""
from __future__ import annotations

from numba.core.compiler import Compiler


class NoAliasCompiler(Compiler):
    """`njit(pipeline_class=NoAliasCompiler)`: the default pipeline with the `noalias` flag set."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags = flags.copy()
        flags.noalias = True
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)
