"""Progress on stderr: sim time, ticks/s and ETA (no rclpy).

On a terminal one line is rewritten in place (``\\r``) about 5 times a second; otherwise (a pipe,
a CI log) a full line is printed every few seconds.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import TextIO


def format_eta(seconds: float | None) -> str:
    """'ETA 1 m 05 s', 'ETA 12 s', 'ETA ?'."""
    if seconds is None or not math.isfinite(seconds):
        return 'ETA ?'
    seconds = max(0, round(seconds))
    minutes, secs = divmod(seconds, 60)
    return f'ETA {minutes} m {secs:02d} s' if minutes else f'ETA {secs} s'


def format_line(sim_s: float, end_s: float, ticks: int, ticks_per_s: float | None,
                eta_s: float | None) -> str:
    """'sim 12.300 / 60.000 s  124 ticks  1,530 ticks/s  ETA 3 s'."""
    rate = f'{ticks_per_s:,.0f} ticks/s' if ticks_per_s is not None else '- ticks/s'
    return f'sim {sim_s:.3f} / {end_s:.3f} s  {ticks} ticks  {rate}  {format_eta(eta_s)}'


class Progress:
    """Rate-limited progress printer; ``update`` is cheap enough to call every loop turn."""

    def __init__(self, end_s: float, stream: TextIO | None = None, tty: bool | None = None,
                 enabled: bool = True, window_s: float = 5.0) -> None:
        self.end_s = end_s
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.enabled = enabled
        self.interval_s = 0.2 if self.tty else 5.0
        self.window_s = window_s
        self._samples: deque[tuple[float, float, int]] = deque()
        self._last_print = -math.inf
        self._printed = False

    def update(self, sim_s: float | None, ticks: int, now: float | None = None) -> None:
        """Record a sample (sim time [s], ticks so far) and print when due."""
        if sim_s is None:
            return
        now = time.monotonic() if now is None else now
        self._samples.append((now, sim_s, ticks))
        while len(self._samples) > 2 and now - self._samples[0][0] > self.window_s:
            self._samples.popleft()
        if self.enabled and now - self._last_print >= self.interval_s:
            self._last_print = now
            self._print(self.line())

    def rates(self) -> tuple[float | None, float | None]:
        """(ticks per wall second, sim seconds per wall second) over the recent window."""
        if len(self._samples) < 2:
            return None, None
        (t0, s0, k0), (t1, s1, k1) = self._samples[0], self._samples[-1]
        if t1 - t0 <= 0:
            return None, None
        return (k1 - k0) / (t1 - t0), (s1 - s0) / (t1 - t0)

    def line(self) -> str:
        if not self._samples:
            return format_line(0.0, self.end_s, 0, None, None)
        _, sim_s, ticks = self._samples[-1]
        ticks_per_s, sim_rate = self.rates()
        eta = (self.end_s - sim_s) / sim_rate if sim_rate else None
        return format_line(sim_s, self.end_s, ticks, ticks_per_s, eta)

    def _print(self, text: str) -> None:
        if self.tty:
            self.stream.write('\r\x1b[K' + text)
        else:
            self.stream.write(text + '\n')
        self.stream.flush()
        self._printed = True

    def note(self, text: str) -> None:
        """A line of its own (e.g. what the run does after its last tick), after any in-place line."""
        if not self.enabled:
            return
        if self.tty and self._printed:
            self.stream.write('\n')
            self._printed = False
        self.stream.write(text + '\n')
        self.stream.flush()

    def finish(self) -> None:
        """Print the last state and end the in-place line."""
        if not self.enabled:
            return
        if self._samples:
            self._print(self.line())
        if self.tty and self._printed:
            self.stream.write('\n')
            self.stream.flush()
