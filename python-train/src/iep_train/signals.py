"""Stopping a run between iterations: Ctrl-C and SIGTERM only ask, the loop decides when."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager


class StopRequest:
    """Set by SIGINT or SIGTERM; a loop reads :attr:`asked` between its steps."""

    def __init__(self) -> None:
        self.asked = False

    def ask(self, signum: int, frame: object) -> None:
        self.asked = True


@contextmanager
def stop_requests() -> Iterator[StopRequest]:
    """A :class:`StopRequest` that SIGINT and SIGTERM set while the block runs; the previous
    handlers are restored after it. Both are installed here, not inherited: a process started
    with ``&`` or under nohup has SIGINT ignored and would never see Ctrl-C otherwise."""
    stop = StopRequest()
    previous = {s: signal.signal(s, stop.ask) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
