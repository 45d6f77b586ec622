"""Stepping a batch's blocks on several threads: never slower than one thread, safe to fork.

The compiled step functions release the GIL, so plain Python threads run them in parallel. A
call hands out the batch's blocks in chunks to whichever thread asks first, the calling thread
included, and helpers that have nothing to do sleep (they never spin). So:

* on an idle machine the threads share the work;
* on a loaded one a helper the operating system does not schedule simply takes no chunk, and
  the calling thread does the work alone, at about the serial speed (numba's OpenMP threads,
  statically split and spinning, were 8-10 times slower than serial there);
* a forked child starts without helpers and makes its own when it first needs them (the
  parent's threads do not exist in it), which GNU OpenMP's threads do not allow;
* two Python threads stepping at once never wait for each other: the one that finds the
  helpers busy runs its blocks alone.

``threads`` is the number of threads a call uses, the calling one included (the CPUs this
process may run on, by default; ``VRD_GYM_THREADS`` overrides it).

Even so, on a machine whose cores are all busy several threads can lose to one (each chunk
costs a few microseconds, and a helper descheduled in the middle of a chunk makes the call wait
for it). :class:`Stepper` therefore chooses, for a sequence of similar calls (an environment's
steps), whichever of one thread or several was faster recently, and keeps trying the other
now and then: both give bit for bit the same results.
"""

from __future__ import annotations

import os
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["MIN_CHUNK_BLOCKS", "Stepper", "available_threads", "run_blocks"]

#: Fewest blocks a thread claims at a time: a chunk costs a few microseconds of Python and
#: dispatch, 2 blocks of 32 landers are ~20 us of work at ten substeps. A call hands out about
#: two chunks per thread.
MIN_CHUNK_BLOCKS = 2


def available_threads() -> int:
    """Threads a multi-threaded call uses: ``VRD_GYM_THREADS`` if set, else the CPUs this
    process may run on."""
    env = os.environ.get("VRD_GYM_THREADS")
    if env is not None:
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"VRD_GYM_THREADS = {env!r} must be a whole number >= 1") from None
        if n < 1:
            raise ValueError(f"VRD_GYM_THREADS = {env!r} is outside its valid range [1, inf)")
        return n
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # (no affinity on this platform)
        return os.cpu_count() or 1


class _Helpers:
    """Helper threads that claim chunks of the current job along with the calling thread."""

    def __init__(self, n_helpers: int):
        self._cv = threading.Condition()
        self.busy = threading.Lock()  # held by the thread whose job the helpers serve
        self._generation = 0
        self._job: tuple[Callable, Sequence[Any]] | None = None
        self._chunk = MIN_CHUNK_BLOCKS
        self._n_blocks = 0
        self._next = 0
        self._running = 0  # chunks claimed and not finished
        self._results: list[Any] = []
        self._error: BaseException | None = None
        self.threads = [threading.Thread(target=self._serve, name=f"vrd-gym-step-{k}",
                                         daemon=True) for k in range(n_helpers)]
        for t in self.threads:
            t.start()

    def _serve(self) -> None:
        seen = 0
        while True:
            with self._cv:
                while self._generation == seen:
                    self._cv.wait()
                seen = self._generation
            self._work()

    def _work(self) -> None:
        """Claim and run chunks of the current job until none is left."""
        while True:
            with self._cv:
                if self._job is None or self._next >= self._n_blocks:
                    return
                lo = self._next
                hi = min(lo + self._chunk, self._n_blocks)
                self._next = hi
                self._running += 1
                fn, args = self._job
            result, error = None, None
            try:
                result = fn(*args, lo, hi)
            except BaseException as exc:  # noqa: BLE001 (re-raised in the calling thread)
                error = exc
            with self._cv:
                self._results.append(result)
                if error is not None and self._error is None:
                    self._error = error
                self._running -= 1
                if self._running == 0 and self._next >= self._n_blocks:
                    self._cv.notify_all()

    def run(self, fn: Callable, args: Sequence[Any], n_blocks: int) -> list[Any]:
        threads = len(self.threads) + 1
        with self._cv:
            self._job = (fn, args)
            self._chunk = max(MIN_CHUNK_BLOCKS, -(-n_blocks // (2 * threads)))
            self._n_blocks = n_blocks
            self._next = 0
            self._running = 0
            self._results = []
            self._error = None
            self._generation += 1
            self._cv.notify_all()
        self._work()
        with self._cv:
            while self._running or self._next < self._n_blocks:
                self._cv.wait()
            self._job = None
            results, error = self._results, self._error
        if error is not None:
            raise error
        return results


_helpers: _Helpers | None = None
_helpers_lock = threading.Lock()


def _forget_helpers() -> None:
    """In a forked child: the parent's helper threads do not exist here."""
    global _helpers, _helpers_lock
    _helpers = None
    _helpers_lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_helpers)


def _get_helpers(n_helpers: int) -> _Helpers:
    global _helpers
    with _helpers_lock:
        if _helpers is None or len(_helpers.threads) != n_helpers:
            _helpers = _Helpers(n_helpers)
        return _helpers


def run_blocks(fn: Callable, args: Sequence[Any], n_blocks: int, threads: int) -> list[Any]:
    """``fn(*args, lo, hi)`` over the block ranges that cover ``range(n_blocks)``, on up to
    ``threads`` threads (the calling one included); returns the calls' results (in no order).

    ``fn`` must release the GIL and treat its blocks independently of the others.
    """
    if threads <= 1 or n_blocks <= MIN_CHUNK_BLOCKS:
        return [fn(*args, 0, n_blocks)]
    helpers = _get_helpers(threads - 1)
    if not helpers.busy.acquire(blocking=False):  # another thread's job: run this one alone
        return [fn(*args, 0, n_blocks)]
    try:
        return helpers.run(fn, args, n_blocks)
    finally:
        helpers.busy.release()


class Stepper:
    """Runs a sequence of similar block calls (an environment's steps) on one thread or on
    ``threads``, whichever was faster recently.

    ``parallel`` True or False fixes the choice. With None, the calls start on ``threads`` and
    the other choice is tried once every few calls (8 at first, twice as many after each trial
    that loses, up to 64: a wrong choice, after a noisy trial, lasts at most that long, and a
    losing trial costs at most one slower call in 64); it takes over when two trials in a row
    beat the median of the current choice's last calls. Only the calls' wall time is measured.
    """

    PROBE_FIRST = 8
    PROBE_MAX = 64
    WINDOW = 8

    def __init__(self, threads: int | None = None, parallel: bool | None = None):
        self.threads = available_threads() if threads is None else int(threads)
        self.parallel = parallel
        self.threaded = parallel is not False and self.threads > 1  # the current choice
        self._recent: deque[float] = deque(maxlen=self.WINDOW)  # the current choice's times
        self._probe_every = self.PROBE_FIRST
        self._probe_in = self.PROBE_FIRST
        self._wins = 0  # consecutive trials of the other choice that won

    def run(self, fn: Callable, args: Sequence[Any], n_blocks: int) -> list[Any]:
        """``fn(*args, lo, hi)`` over ``range(n_blocks)`` (see :func:`run_blocks`)."""
        if self.parallel is not None or self.threads <= 1:
            return run_blocks(fn, args, n_blocks, self.threads if self.threaded else 1)
        self._probe_in -= 1
        trial = self._probe_in <= 0 and len(self._recent) == self.WINDOW
        threaded = self.threaded != trial
        t0 = time.perf_counter()
        results = run_blocks(fn, args, n_blocks, self.threads if threaded else 1)
        seconds = time.perf_counter() - t0
        if not trial:
            self._recent.append(seconds)
        elif seconds < statistics.median(self._recent):
            self._wins += 1
            self._probe_in = 1  # confirm at once
            if self._wins == 2:  # the other choice takes over
                self.threaded = threaded
                self._recent.clear()
                self._wins = 0
                self._probe_every = self._probe_in = self.PROBE_FIRST
        else:
            self._wins = 0
            self._probe_every = min(2 * self._probe_every, self.PROBE_MAX)
            self._probe_in = self._probe_every
        return results
