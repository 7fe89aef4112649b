"""Run the FE step on several threads (docs/fe.md, "Threads"): the split of the nodes and
elements between the threads, and the threads that run
:func:`~spinweb.core.fe.parallel_kernels.advance_part_jit` together.

The threads are Python threads calling the ``nogil`` kernel; they meet at spin barriers inside
it, two per step (one of them split), and are started for each compiled chunk (hundreds to
thousands of steps, so the ~0.1 ms of starting them is out of the step), so nothing outlives a
call.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from . import kernels as K
from . import parallel_kernels as PK
from .atomics import B_SIZE

_ACC_TO_HUB = (
    (PK.A_DAMP, K.H_DISS_DAMPING),
    (PK.A_MASS, K.H_DISS_MASS),
    (PK.A_FRIC, K.H_DISS_FRICTION),
    (PK.A_CAP, K.H_DISS_CAPTURE),
    (PK.A_MASS_PENDING, K.H_MASS_PENDING),
    (PK.A_FRIC_PENDING, K.H_FRICTION_PENDING),
    (PK.A_CAPTURES, K.H_CAPTURES),
    (PK.A_RELEASES, K.H_RELEASES),
)


def split_nodes(elem: np.ndarray, n_nodes: int, threads: int) -> np.ndarray:
    """Owner thread of each node: ``threads`` contiguous ranges of node numbers with about
    equal work (a node's work taken as 1 + its number of elements). The web's nodes are
    numbered row by row and the arms' arm by arm, so the ranges touch along a line of the net
    (or not at all) and few elements cross them."""
    deg = np.bincount(elem.ravel(), minlength=n_nodes).astype(float) if elem.size else None
    work = 1.0 + (deg if deg is not None else np.zeros(n_nodes))
    edges = np.cumsum(work) - 0.5 * work
    owner = np.minimum((edges / work.sum() * threads).astype(np.int64), threads - 1)
    return owner


class Partition:
    """Each thread's nodes and elements for :func:`advance_part_jit` (padded 2-D arrays), and
    the scratch arrays the kernel copies each thread's elements into (allocated once)."""

    def __init__(self, elem: np.ndarray, n_nodes: int, threads: int) -> None:
        owner = split_nodes(elem, n_nodes, threads)
        self.threads = threads
        self.owner = owner
        # owners are non-decreasing in the node number: each thread's nodes are one range
        lo = np.searchsorted(owner, np.arange(threads), side="left")
        hi = np.searchsorted(owner, np.arange(threads), side="right")
        self.node_range = np.stack([lo, hi], axis=1).astype(np.int64)
        self.n_nodes = (hi - lo).astype(np.int64)
        oa = owner[elem[:, 0]] if elem.size else np.zeros(0, dtype=np.int64)
        ob = owner[elem[:, 1]] if elem.size else np.zeros(0, dtype=np.int64)
        elists = []
        sides = []
        inner = []
        for t in range(threads):
            s = np.where(oa == t, PK.SIDE_A, 0) | np.where(ob == t, PK.SIDE_B, 0)
            both = PK.SIDE_A | PK.SIDE_B
            # the thread's own elements first (in their order), then those it shares
            idx = np.concatenate([np.flatnonzero(s == both), np.flatnonzero((s > 0) & (s < both))])
            elists.append(idx.astype(np.int32))
            sides.append(s[idx].astype(np.int8))
            inner.append(int(np.count_nonzero(s == both)))
        self.n_inner = np.array(inner, dtype=np.int64)
        self.n_elem = np.array([len(x) for x in elists], dtype=np.int64)
        width = max(1, int(self.n_elem.max()))
        self.elist = np.zeros((threads, width), dtype=np.int32)
        self.side = np.zeros((threads, width), dtype=np.int8)
        for t in range(threads):
            self.elist[t, : len(elists[t])] = elists[t]
            self.side[t, : len(sides[t])] = sides[t]
        # each thread's own copy of its elements' arrays, in its order (filled by the kernel)
        self.pe = np.zeros((threads, width, 2), dtype=np.int32)
        self.pl0 = np.zeros((threads, width))
        self.pkel = np.zeros((threads, width))
        self.pez = np.zeros((threads, width))
        self.pfd = np.zeros((threads, width))
        #: elements computed by two threads (each adding to its own node)
        self.shared_elements = int(np.count_nonzero(oa != ob))


class ParallelStepper:
    """``threads`` threads advancing one state together; :meth:`advance` takes
    :func:`~spinweb.core.fe.kernels.advance_jit`'s arguments and returns the steps done."""

    def __init__(self, elem: np.ndarray, n_nodes: int, threads: int) -> None:
        self.part = Partition(elem, n_nodes, threads)
        self.threads = threads
        self.red = np.zeros((threads, PK.R_SIZE))
        self.acc = np.zeros((threads, PK.A_SIZE))

    def advance(self, *args: Any) -> int:
        """``advance_jit(*args)`` on the threads (``args`` as for ``advance_jit``)."""
        nsteps = args[16]
        hub = args[13]
        if nsteps <= 0:
            return 0
        pt = self.part
        ctl = np.zeros(B_SIZE, dtype=np.int64)
        self.acc[:] = 0.0

        def one(tid: int) -> int:
            return int(
                PK.advance_part_jit(
                    tid,
                    self.threads,
                    ctl,
                    self.red,
                    self.acc,
                    pt.node_range,
                    pt.n_inner,
                    pt.elist,
                    pt.side,
                    pt.n_elem,
                    pt.pe,
                    pt.pl0,
                    pt.pkel,
                    pt.pez,
                    pt.pfd,
                    *args,
                )
            )

        others = [threading.Thread(target=one, args=(t,)) for t in range(1, self.threads)]
        for th in others:
            th.start()
        done = one(0)
        for th in others:
            th.join()
        for a, h in _ACC_TO_HUB:
            hub[h] = float(np.sum(self.acc[:, a]))
        return done
