"""Timing shared by the benchmark scripts of scripts/ (imported from beside them: run
them as `python scripts/<name>.py`)."""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np


def interleaved(
    fs: list[Callable[[], Any]], repeat: int, rounds: int = 10
) -> list[tuple[float, float, Any]]:
    """Best, median and last result of each of `fs`, run `repeat` times each in `rounds`
    interleaved rounds: this VM's speed drifts over seconds, and running one side's runs
    all before the other's let the drift decide the ratio (in bench_identify_numpy.py,
    trical's 300 runs take a tenth of a second, numpy's one second)."""
    times: list[list[float]] = [[] for _ in fs]
    out: list[Any] = [None for _ in fs]
    per_round = max(1, repeat // rounds)
    for _ in range(rounds):
        for k, f in enumerate(fs):
            for _ in range(per_round):
                t0 = time.perf_counter()
                out[k] = f()
                times[k].append(time.perf_counter() - t0)
    return [(min(t), float(np.median(t)), o) for t, o in zip(times, out)]
