"""Log lines that a crowd cannot multiply: one line a second at most, with a count.

A hall of 200 phones that lose the Wi-Fi at once, or a flood of refused connections,
would otherwise write a line each: megabytes of log, and a server that blocks on its own
log when nobody reads the pipe it writes to.
"""

from __future__ import annotations

import logging
import time


class Throttled:
    """``warn(msg)``: a warning on ``log`` at most once a second, with how many happened."""

    def __init__(self, log: logging.Logger, interval_s: float = 1.0):
        self.log, self.interval_s = log, interval_s
        self.last = float("-inf")
        self.count = 0

    def __call__(self, msg: str) -> None:
        self.count += 1
        now = time.monotonic()
        if now - self.last >= self.interval_s:
            self.log.warning("%s (%d since the last such line)", msg, self.count)
            self.last, self.count = now, 0
