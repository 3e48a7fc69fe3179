"""The owner-computes scatter that element forces (springs, altitude terms) share.

A force on k particles per element can be added in two ways with the same result:

* serially, element by element, each adding its k rows into f (small systems: no thread
  wake-up);
* in two parallel passes: every element writes its force rows into its own row of a
  buffer, then every particle sums the rows that belong to it, listed in a CSR adjacency
  in increasing element order. No two threads write the same memory and every sum has a
  fixed order, so the result is bit-identical at any thread count.

Which one runs depends only on the number of elements (``PARALLEL_MIN_ITEMS``), never on
the number of threads: an empty adjacency selects the serial scatter.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Scatter(NamedTuple):
    ptr: np.ndarray  # (n + 1,) int64: particle i's entries are entry[ptr[i]:ptr[i + 1]]; (0,) serial
    entry: np.ndarray  # (k m,) int64: k element + slot
    buf: np.ndarray  # (m, width) the parallel pass's rows; (0, width) when serial


def build_adjacency(idx: np.ndarray, n: int):
    """CSR adjacency of elements per particle, for ``n`` particles and ``idx`` (m, k).

    Returns ``ptr`` (n+1,) int64 and ``entry`` (k m,) int64, where particle i's entries
    are ``entry[ptr[i]:ptr[i+1]]``, each encoded as k e + slot (springs: k = 2, slot 0
    when i is the spring's first particle; altitude terms: k = 4), in increasing element
    order.
    """
    ends = idx.reshape(-1)
    entry = np.argsort(ends, kind="stable").astype(np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ends, minlength=n), out=ptr[1:])
    return ptr, entry


def scatter(ptr: np.ndarray, entry: np.ndarray, m: int, width: int) -> Scatter:
    """The packed scatter of m elements with ``width`` force components each: a fresh
    buffer when the adjacency selects the parallel passes, an empty one otherwise."""
    return Scatter(ptr, entry, np.empty((m if ptr.shape[0] > 1 else 0, width)))
