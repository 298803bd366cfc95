"""What one client may cost the bridge: frame size, message rate, queued bytes, and the count of clients.

The figures bound the bridge's memory whatever its clients do: at most ``clients``
connections, each with at most ``frame_bytes`` × ``receive_queue`` of frames read ahead
and ``outbox_bytes`` of frames queued for it, plus what the session has latched. A
slow subscriber loses its oldest queued frames (counted and reported), never the
session its rate.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    frame_bytes: int = 1 << 20  # a larger frame closes its connection with 1009 (message too big)
    messages_per_s: float = 200.0  # a client's messages beyond this rate (and its burst) are dropped
    burst: float = 400.0
    clients: int = 100  # more connections are refused with HTTP 503
    outbox_bytes: int = 512 * 1024  # frames queued for one client; beyond it the oldest go
    receive_queue: int = 8  # frames the websockets library reads ahead of the bridge, per client
    auth_timeout_s: float = 10.0  # a connection that needs a token and has not sent one is closed
    reports_per_s: float = 2.0  # session error events about one client (and refused connections)
    report_burst: float = 10.0


class TokenBucket:
    """``rate`` tokens a second up to ``burst``; each message takes one (a classic token bucket)."""

    def __init__(self, rate: float, burst: float, now: float):
        self.rate, self.burst = rate, burst
        self.tokens, self.stamp = burst, now

    def take(self, now: float) -> bool:
        self.tokens = min(self.burst, self.tokens + max(0.0, now - self.stamp) * self.rate)
        self.stamp = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False
