"""How many threads the kernels use: the cores that other processes leave idle.

On a machine shared with other jobs, a parallel region waits for its slowest thread; a
thread that has to share its core with another process stalls every region it is part
of, and a run with two threads on two busy cores can be 20x slower than with one
(measured in bench/RESULTS.md, "Threads under load"). ``ThreadPolicy`` looks, between
frames, at how busy the cores this process may run on were while it ran (``/proc/stat``
for those cores, minus this process's own CPU time) and sets numba's thread count to the
cores left idle, at least one. Every kernel gives bit-identical results at any thread
count, so this changes speed only.

An explicit ``--threads N`` (or ``HAIRSIM_THREADS=fixed``) keeps the count fixed. Where
``/proc/stat`` cannot be read the count stays as numba started it.
"""

from __future__ import annotations

import os
import time

#: Shortest interval between two decisions [s] (the kernel counts CPU time in 10 ms ticks).
WINDOW_S = 0.5


def _cores() -> list[int]:
    try:
        return sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return list(range(os.cpu_count() or 1))


def _busy_seconds(cores: list[int]) -> float | None:
    """CPU seconds the given cores have spent busy since boot (all processes), or None."""
    try:
        with open("/proc/stat") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return None
    hz = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    wanted = {f"cpu{c}" for c in cores}
    busy = 0
    seen = 0
    for line in lines:
        fields = line.split()
        if fields and fields[0] in wanted:
            user, nice, system, _idle, _iowait, irq, softirq, steal = (int(v) for v in fields[1:9])
            busy += user + nice + system + irq + softirq + steal
            seen += 1
    return busy / hz if seen == len(cores) else None


def _own_seconds() -> float:
    t = os.times()
    return t.user + t.system


class ThreadPolicy:
    """Call :meth:`update` between frames; it returns the thread count now in use."""

    def __init__(self, requested: int | None = None):
        import numba

        self._numba = numba
        self.cores = _cores()
        self.limit = min(numba.config.NUMBA_NUM_THREADS, len(self.cores))
        self.fixed = requested is not None or os.environ.get("HAIRSIM_THREADS") == "fixed"
        self._sample = self._now()
        if self._sample[1] is None:
            self.fixed = True

    def _now(self):
        return time.perf_counter(), _busy_seconds(self.cores), _own_seconds()

    def update(self) -> int:
        current = self._numba.get_num_threads()
        if self.fixed or self.limit <= 1:
            return current
        wall0, busy0, own0 = self._sample
        wall, busy, own = now = self._now()
        if wall - wall0 < WINDOW_S or busy is None:
            return current
        self._sample = now
        others = max(0.0, (busy - busy0) - (own - own0)) / (wall - wall0)  # cores busy with other work
        idle = len(self.cores) - others
        threads = max(1, min(self.limit, int(idle + 0.5)))
        if threads != current:
            self._numba.set_num_threads(threads)
        return threads
