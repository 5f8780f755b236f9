"""Jobs in forked worker processes that fail, rather than wait forever, when a worker dies.

``multiprocessing.Pool`` loses the task of a worker that is killed (out of memory, a crash in a
native library after the fork) and waits for its result forever; ``ProcessPoolExecutor`` notices
the dead process and raises, which becomes a one-line error here.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import TypeVar

from topics.errors import DataError

Job = TypeVar("Job")
Result = TypeVar("Result")


def map_in_workers(fn: Callable[[Job], Result], jobs: Iterable[Job], workers: int, chunksize: int = 8) -> Iterator[Result]:
    """``fn(job)`` for every job, in order, computed by ``workers`` forked processes (fork keeps
    start-up cheap); an exception ``fn`` raises reaches the caller once the jobs already running
    end (``Executor.map`` cancels the others), and a worker that dies raises ``DataError``."""
    try:
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
            yield from pool.map(fn, jobs, chunksize=chunksize)
    except BrokenProcessPool:
        raise DataError("a worker process died while reading or writing the data (out of memory, or a crash in an image "
                        "library); with one worker (topics-data ... --workers 1) the error names the file") from None
