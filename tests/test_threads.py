"""The load-aware thread count: the cores other processes leave idle, at least one."""

import multiprocessing
import time

import numba
import pytest

from hairsim import threads as th


def _spin(stop):
    while not stop.is_set():
        sum(range(10_000))


@pytest.fixture
def restore_threads():
    n = numba.get_num_threads()
    yield
    numba.set_num_threads(n)


def fake_machine(monkeypatch, cores, clock):
    """A machine whose cores and CPU counters the test drives through ``clock``."""
    monkeypatch.setattr(th, "_cores", lambda: list(range(cores)))
    monkeypatch.setattr(th, "_busy_seconds", lambda c: clock["busy"])
    monkeypatch.setattr(th, "_own_seconds", lambda: clock["own"])
    monkeypatch.setattr(th.time, "perf_counter", lambda: clock["wall"])


@pytest.mark.parametrize("others, own, expected", [(0.0, 2.0, 2), (1.0, 1.0, 1), (2.0, 1.0, 1), (0.3, 1.7, 2),
                                                   (0.7, 1.3, 1)])
def test_threads_are_the_cores_left_idle(monkeypatch, restore_threads, others, own, expected):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    clock = {"busy": 100.0, "own": 10.0, "wall": 50.0}
    fake_machine(monkeypatch, 2, clock)
    policy = th.ThreadPolicy()
    clock.update(busy=100.0 + others + own, own=10.0 + own, wall=51.0)  # one second later
    assert policy.update() == expected == numba.get_num_threads()


def test_no_decision_inside_the_window_and_a_fixed_count_stays(monkeypatch, restore_threads):
    clock = {"busy": 0.0, "own": 0.0, "wall": 0.0}
    fake_machine(monkeypatch, 2, clock)
    numba.set_num_threads(1)
    policy = th.ThreadPolicy()
    clock.update(busy=0.1, own=0.1, wall=th.WINDOW_S / 2)
    assert policy.update() == 1  # too soon to tell
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    fixed = th.ThreadPolicy(requested=numba.config.NUMBA_NUM_THREADS)
    clock.update(busy=10.0, own=0.1, wall=5.0)  # the machine is saturated by others
    assert fixed.update() == numba.config.NUMBA_NUM_THREADS  # --threads N is obeyed


def test_real_busy_processes_bring_the_count_to_one(restore_threads):
    policy = th.ThreadPolicy()
    if policy.fixed or policy.limit < 2:
        pytest.skip("one core, or no /proc/stat: nothing to decide")
    stop = multiprocessing.Event()
    load = [multiprocessing.Process(target=_spin, args=(stop,), daemon=True) for _ in range(len(policy.cores))]
    for p in load:
        p.start()
    try:
        policy.update()  # restart the window with the load running
        time.sleep(th.WINDOW_S * 1.5)
        assert policy.update() == 1
    finally:
        stop.set()
        for p in load:
            p.join()
