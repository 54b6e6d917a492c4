"""Independent host-side computations run on all CPU cores, results in input order.

XLA runs one dense factorization or one time integration on one core; a loop of independent
ones (per-run Stokeslet solves, the flexible-flagellum runs of several k_H) leaves the other
cores idle. JAX releases the GIL while it computes, so threads run such calls side by side.
Each call computes exactly what it computes alone: results do not depend on the worker count.
`JAXFLICK_WORKERS` (an integer >= 1) overrides the default, the number of CPU cores.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

__all__ = ["n_workers", "thread_map"]


def n_workers() -> int:
    """Worker threads: `JAXFLICK_WORKERS` if set, else the number of CPU cores."""
    value = os.environ.get("JAXFLICK_WORKERS")
    if value is None:
        return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"JAXFLICK_WORKERS = {value!r} is invalid: it must be an integer >= 1")
    return n


def thread_map(fn, items, *, progress=None) -> list:
    """[fn(x) for x in items], computed by `n_workers()` threads, in input order.

    The first item runs alone, so that a function compiled on first use is compiled once and
    then reused by the threads.

    **Arguments:** `fn` (one argument), `items` (a sequence), `progress` (an optional tqdm
    bar, advanced by one per finished item).
    **Returns:** the list of results.
    **Raises:** the first exception any call raised (the other calls still finish).
    """
    items = list(items)
    workers = min(n_workers(), len(items))

    def call(x):
        out = fn(x)
        if progress is not None:
            progress.update(1)
        return out

    if workers <= 1 or len(items) < 3:
        return [call(x) for x in items]
    first = call(items[0])
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return [first, *pool.map(call, items[1:])]
