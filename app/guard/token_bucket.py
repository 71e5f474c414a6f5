"""Token buckets: a rate (tokens per second) with a burst allowance, on an injectable clock."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Hashable

from app.guard.errors import GuardConfigError

Clock = Callable[[], float]
"""Seconds on a monotonic clock (``time.monotonic`` unless a test injects one)."""


@dataclasses.dataclass(frozen=True)
class RateLimit:
    """How often something may happen.

    Attributes:
        per_second: Sustained rate, events per second (> 0).
        burst: Events allowed at once after a quiet spell (>= 1).
    """

    per_second: float
    burst: float = 1.0

    def __post_init__(self) -> None:
        if not (self.per_second > 0.0 and self.per_second < float("inf")):
            raise GuardConfigError(f"invalid rate limit per_second={self.per_second!r}: expected a finite number > 0")
        if not (self.burst >= 1.0 and self.burst < float("inf")):
            raise GuardConfigError(f"invalid rate limit burst={self.burst!r}: expected a finite number >= 1")


class TokenBucket:
    """One bucket: ``take()`` succeeds while tokens remain; tokens refill at ``limit.per_second``.

    Args:
        limit: The rate and burst.
        clock: Monotonic seconds.
    """

    def __init__(self, limit: RateLimit, clock: Clock = time.monotonic):
        self.limit = limit
        self._clock = clock
        self._tokens = limit.burst
        self._last = clock()

    def take(self, cost: float = 1.0) -> bool:
        """Spend ``cost`` tokens if available; returns False (spending nothing) otherwise."""
        now = self._clock()
        # A clock that steps back (it should not) must not mint tokens.
        elapsed = max(0.0, now - self._last)
        self._last = now
        self._tokens = min(self.limit.burst, self._tokens + elapsed * self.limit.per_second)
        if self._tokens >= cost:
            self._tokens -= cost
            return True
        return False

    def full(self) -> bool:
        """True when the bucket has refilled to its burst (it is then the same as a new one)."""
        return self._tokens + max(0.0, self._clock() - self._last) * self.limit.per_second >= self.limit.burst


MAX_KEYS = 4096
"""Buckets kept before the full ones are forgotten (keys are peer addresses or client ids)."""


class KeyedBuckets:
    """One :class:`TokenBucket` per key (e.g. per client id), created on first use; thread-safe.

    Args:
        limit: The rate and burst of every bucket.
        clock: Monotonic seconds.
    """

    def __init__(self, limit: RateLimit, clock: Clock = time.monotonic):
        self.limit = limit
        self._clock = clock
        self._buckets: dict[Hashable, TokenBucket] = {}
        self._lock = threading.Lock()

    def take(self, key: Hashable, cost: float = 1.0) -> bool:
        """Spend from ``key``'s bucket; False when it is empty."""
        with self._lock:
            bucket = self._buckets.get(key)
            if bucket is None:
                if len(self._buckets) >= MAX_KEYS:  # many keys (addresses): full buckets equal new ones
                    self._buckets = {k: b for k, b in self._buckets.items() if not b.full()}
                bucket = self._buckets[key] = TokenBucket(self.limit, self._clock)
            return bucket.take(cost)

    def forget(self, key: Hashable) -> None:
        """Forget ``key``'s bucket (a client left)."""
        with self._lock:
            self._buckets.pop(key, None)

    def forget_where(self, predicate: Callable[[Hashable], bool]) -> None:
        """Forget every bucket whose key matches (e.g. all of one client's)."""
        with self._lock:
            for key in [k for k in self._buckets if predicate(k)]:
                del self._buckets[key]
