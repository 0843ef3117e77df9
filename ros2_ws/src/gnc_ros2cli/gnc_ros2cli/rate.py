"""Receive-rate statistics of ``ros2 topic hz``: a window of message intervals, pure Python.

Same rules as ros2topic's hz: the first message starts the clock; every later one adds the
interval since the previous one (a window of the last N intervals); a report is due once a
second of message time has passed since the previous report (none at the first chance, as
the real one); a clock that jumps backwards restarts the statistics.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class RateReport:
    """Statistics over ``window`` intervals: rate [Hz], min/max/std dev of the intervals [s]."""

    rate_hz: float
    min_s: float
    max_s: float
    std_dev_s: float
    window: int

    def text(self) -> str:
        """The two lines the real ``ros2 topic hz`` prints."""
        return (f'average rate: {self.rate_hz:.3f}\n\tmin: {self.min_s:.3f}s '
                f'max: {self.max_s:.3f}s std dev: {self.std_dev_s:.5f}s window: {self.window}')


class RateWindow:
    """Message arrival times in, rate reports out (integer nanoseconds throughout)."""

    def __init__(self, window_size: int) -> None:
        if window_size < 1:
            raise ValueError(f'window size must be a positive number of messages, got '
                             f'{window_size}')
        self._intervals: collections.deque[int] = collections.deque(maxlen=window_size)
        self._last_ns: int | None = None
        self._last_report_ns = 0

    def add(self, t_ns: int) -> None:
        """Record a message received at ``t_ns`` [ns]."""
        if self._last_ns is None or t_ns < self._last_ns:
            self._intervals.clear()
        else:
            self._intervals.append(t_ns - self._last_ns)
        self._last_ns = t_ns

    def report(self) -> RateReport | None:
        """A report if one is due (see the module docstring), else None."""
        if not self._intervals:
            return None
        if self._last_report_ns == 0:
            self._last_report_ns = self._last_ns
            return None
        if self._last_ns < self._last_report_ns + NS_PER_S:
            return None
        self._last_report_ns = self._last_ns
        return summarize(list(self._intervals))


def summarize(intervals_ns: list[int]) -> RateReport:
    """Rate and spread of message intervals [ns] (population std dev, as the real hz)."""
    n = len(intervals_ns)
    mean = sum(intervals_ns) / n
    std_dev = math.sqrt(sum((x - mean) ** 2 for x in intervals_ns) / n)
    return RateReport(rate_hz=NS_PER_S / mean if mean > 0 else 0.0,
                      min_s=min(intervals_ns) / NS_PER_S, max_s=max(intervals_ns) / NS_PER_S,
                      std_dev_s=std_dev / NS_PER_S, window=n)
