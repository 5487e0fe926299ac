"""The one clock of the emulated host: integer nanoseconds, forward only."""

from __future__ import annotations

__all__ = ["Clock"]


class Clock:
    """Virtual time of the emulation, in integer nanoseconds.

    One clock is made per run and passed to whoever needs it; there is no
    global clock and no wall-clock time inside the emulation.

    Parameters
    ----------
    start_ns : int, optional
        Initial time, default 0.
    """

    __slots__ = ("_now",)

    def __init__(self, start_ns: int = 0) -> None:
        if not isinstance(start_ns, int) or isinstance(start_ns, bool) or start_ns < 0:
            raise ValueError(f"start_ns must be a non-negative integer, got {start_ns!r}")
        self._now = start_ns

    @property
    def now_ns(self) -> int:
        """Current virtual time (ns), read-only."""
        return self._now

    def advance(self, delta_ns: int) -> int:
        """Move time forward by ``delta_ns`` (>= 0) and return the new time."""
        if delta_ns < 0:
            raise ValueError(f"time only moves forward; delta_ns={delta_ns!r}")
        self._now += int(delta_ns)
        return self._now

    def advance_to(self, t_ns: int) -> int:
        """Move time forward to ``t_ns`` if it lies ahead; never backwards."""
        if t_ns > self._now:
            self._now = int(t_ns)
        return self._now

    def __repr__(self) -> str:
        return f"Clock(now_ns={self._now})"
