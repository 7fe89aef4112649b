"""Atomic integer operations and a spin barrier for kernels that run on several threads.

Numba has no atomics of its own; these intrinsics emit LLVM's ``atomicrmw`` and atomic
``load`` (sequentially consistent / acquire) on an element of an ``int64`` array, a
``pause`` in the spin loop and, after a while of spinning, ``sched_yield`` so a waiting thread
hands its core to the one it waits for when the machine has more threads than cores
(docs/fe.md, "Threads").

The threads are ordinary Python threads, each calling a ``nogil`` kernel: no numba threading
layer is involved, so several runs can use the kernel at the same time (an ensemble's
members).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .._numba import njit

# the barrier's counters sit a cache line apart (8 int64 = 64 bytes)
B_COUNT = 0  # threads arrived in the current round
B_ROUND = 8  # rounds completed
B_SIZE = 16
SPINS_BEFORE_YIELD = 2000  # pause loops (~0.1 ms) before a waiting thread yields its core


@intrinsic
def atomic_add_jit(typingctx, arr, idx, val):
    """``arr[idx] += val`` atomically (sequentially consistent); returns the old value."""
    sig = types.int64(arr, idx, val)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]])
        value = context.cast(builder, args[2], signature.args[2], types.int64)
        return builder.atomic_rmw("add", ptr, value, "seq_cst")

    return sig, codegen


@intrinsic
def atomic_load_jit(typingctx, arr, idx):
    """``arr[idx]`` read atomically (acquire: the writes before the matching release are
    seen)."""
    sig = types.int64(arr, idx)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]])
        return builder.load_atomic(ptr, "acquire", 8)

    return sig, codegen


@intrinsic
def cpu_pause_jit(typingctx):
    """The x86 ``pause`` hint of a spin loop."""
    sig = types.void()

    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), []), "llvm.x86.sse2.pause"
        )
        builder.call(fn, [])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def sched_yield_jit(typingctx):
    """The C library's ``sched_yield()``: give the core to another runnable thread."""
    sig = types.int32()

    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(32), []), "sched_yield"
        )
        return builder.call(fn, [])

    return sig, codegen


@njit(nogil=True, cache=True)
def barrier_arrive_jit(ctl, nthreads):
    """Arrive at the barrier ``ctl`` (``B_SIZE`` int64 zeros at the start) without waiting:
    the first half of :func:`barrier_jit`, so a thread can do work of its own before
    :func:`barrier_wait_jit`. Every write the thread made before arriving is seen by every
    thread after its wait."""
    if nthreads > 1:
        if atomic_add_jit(ctl, B_COUNT, 1) == nthreads - 1:  # the last one in
            atomic_add_jit(ctl, B_COUNT, -nthreads)
            atomic_add_jit(ctl, B_ROUND, 1)


@njit(nogil=True, cache=True)
def barrier_wait_jit(ctl, nthreads, round_):
    """Wait until every one of the ``nthreads`` threads has arrived (:func:`barrier_arrive_jit`)
    at the barrier after the caller's ``round_`` barriers passed (start 0); returns
    ``round_ + 1``."""
    if nthreads > 1:
        spins = 0
        while atomic_load_jit(ctl, B_ROUND) == round_:
            spins += 1
            if spins < SPINS_BEFORE_YIELD:
                cpu_pause_jit()
            else:
                sched_yield_jit()
    return round_ + 1


@njit(nogil=True, cache=True)
def barrier_jit(ctl, nthreads, round_):
    """Wait until ``nthreads`` threads have called this with the same ``ctl`` (``B_SIZE``
    zeros at the start); ``round_`` is the caller's count of barriers passed (start 0),
    returned plus one. Every write a thread made before the barrier is seen by every thread
    after it."""
    barrier_arrive_jit(ctl, nthreads)
    return barrier_wait_jit(ctl, nthreads, round_)
