"""Shared timing helper of the benchmark scripts (run them from the repository root)."""

import statistics
import time


def median_time(function, repeat: int):
    """Median wall time (s) of ``repeat`` calls of ``function`` and the last call's result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result
