"""Where an iteration's time goes: wall time per named part, summed over iterations, and the
table ``python -m iep_train.train --profile N`` prints."""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager


class Profile:
    """Wall time spent in each part of the iterations, summed (``--profile`` prints it)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - start

    def table(self, iterations: int) -> str:
        """Milliseconds per iteration of each part and its share of the whole iteration (the
        part named ``iteration``); the rest is the networks' forward passes and the losses."""
        whole = self.seconds["iteration"]
        parts = {k: v for k, v in self.seconds.items() if k != "iteration"}
        parts["forward passes and losses (the rest)"] = whole - sum(parts.values())
        lines = [f"{'part':<40}{'ms / iteration':>16}{'share':>8}"]
        for name, seconds in parts.items():
            lines.append(f"{name:<40}{1000 * seconds / iterations:>16.1f}{seconds / whole:>8.0%}")
        lines.append(f"{'one iteration':<40}{1000 * whole / iterations:>16.1f}{1:>8.0%}")
        return "\n".join(lines)
