"""Training progress, for a terminal and for logs alike: steps done, the steady env steps/s and an ETA.

Chunks that compiled (a process's first: one program serves every chunk length) are left out
of the rate, so neither the first rate nor the last one reports compile time as training speed. On a
terminal a rich bar redraws in place; elsewhere (CI, multirun children, `> log`) one line is printed
every `every_s` seconds and at the end, with the same fields.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Callable, TextIO


class SteadyRate:
    """Steps per second over the chunks that did not compile; None until one such chunk has run."""

    def __init__(self):
        self.steps = 0
        self.seconds = 0.0

    def add(self, steps: int, seconds: float, compiled: bool) -> None:
        if not compiled and seconds > 0:
            self.steps += steps
            self.seconds += seconds

    @property
    def per_second(self) -> float | None:
        return self.steps / self.seconds if self.seconds > 0 else None

    def eta_s(self, remaining_steps: int) -> float | None:
        rate = self.per_second
        return remaining_steps / rate if rate else None


def clock_text(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "-"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"


def remaining(elapsed: float, done: float, total: float) -> str:
    """'40% done, about 0:12:00 left': the pace so far (work per second) applied to the work still to do."""
    if done >= total:
        return "100% done"
    left = elapsed * (total - done) / done if done > 0 else None
    return f"{done / total:.0%} done, about {clock_text(left)} left"


class Progress:
    """Progress of one training run in steps per seed; `update` after every chunk, `close` at the end."""

    def __init__(self, enabled: bool, total_steps: int, done_steps: int, label: str, num_seeds: int = 1,
                 every_s: float = 30.0, stream: TextIO | None = None, clock: Callable[[], float] = time.monotonic):
        self.enabled, self.total, self.label, self.num_seeds = enabled, total_steps, label, num_seeds
        self.every_s, self.clock = every_s, clock
        self.stream = stream if stream is not None else sys.stdout
        self.rate = SteadyRate()
        self.last_print: float | None = None
        self.bar = None
        if enabled and self.stream.isatty():
            from rich.progress import BarColumn, MofNCompleteColumn, Progress as RichProgress, TextColumn

            self.bar = RichProgress(
                TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TextColumn("steps per seed · {task.fields[rate]} · ETA {task.fields[eta]} · return {task.fields[ret]}"),
            )
            self.task = self.bar.add_task(label, total=total_steps, completed=done_steps, rate="compiling", eta="-",
                                          ret="-")
            self.bar.start()

    def fields(self, done_steps: int, mean_return: float) -> dict:
        rate = self.rate.per_second
        return {
            "rate": "compiling" if rate is None else f"{rate * self.num_seeds:,.0f} env steps/s (all seeds)",
            "eta": clock_text(self.rate.eta_s(self.total - done_steps)),
            "ret": "-" if mean_return is None or math.isnan(mean_return) else f"{mean_return:.1f}",
        }

    def update(self, done_steps: int, chunk_steps: int, chunk_seconds: float, compiled: bool,
               mean_return: float) -> None:
        """One chunk done: `chunk_steps` per seed in `chunk_seconds`; `compiled` if it included compilation."""
        self.rate.add(chunk_steps, chunk_seconds, compiled)
        if not self.enabled:
            return
        f = self.fields(done_steps, mean_return)
        if self.bar is not None:
            self.bar.update(self.task, completed=done_steps, **f)
            return
        now = self.clock()
        if self.last_print is None or now - self.last_print >= self.every_s or done_steps >= self.total:
            self.last_print = now
            print(f"[{self.label}] {done_steps:,}/{self.total:,} steps per seed · {f['rate']} · ETA {f['eta']} · "
                  f"return {f['ret']}", file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
