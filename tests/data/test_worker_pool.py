"""Forked worker pools: results in order, the worker's own errors, and a dead worker as an error rather than a hang."""

import os
import threading

import pytest

from topics.data.worker_pool import map_in_workers
from topics.errors import DataError


def square(x: int) -> int:
    return x * x


def refuse_seven(x: int) -> int:
    if x == 7:
        raise DataError("job 7 is bad")
    return x


def die_at_seven(x: int) -> int:
    if x == 7:
        os._exit(1)  # what the kernel's OOM killer or a native crash leaves: no exception, no result
    return x


def test_results_come_back_in_order():
    assert list(map_in_workers(square, range(40), 2, chunksize=3)) == [x * x for x in range(40)]


def test_an_error_raised_in_a_worker_reaches_the_caller():
    with pytest.raises(DataError, match="job 7 is bad"):
        list(map_in_workers(refuse_seven, range(40), 2))


def test_a_worker_that_dies_is_an_error_not_a_hang():
    outcome: list[BaseException] = []

    def consume() -> None:
        try:
            list(map_in_workers(die_at_seven, range(40), 2))
        except BaseException as exc:  # noqa: BLE001 (handed to the test thread)
            outcome.append(exc)

    worker = threading.Thread(target=consume, daemon=True)  # multiprocessing.Pool would wait here forever
    worker.start()
    worker.join(timeout=60)
    assert not worker.is_alive(), "the pool waited for a dead worker"
    assert len(outcome) == 1 and isinstance(outcome[0], DataError) and "worker process died" in str(outcome[0])
