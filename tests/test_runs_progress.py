"""The progress display: a rate and an ETA that leave compile time out, and a line every N seconds off a terminal."""
from __future__ import annotations

import io

from isli.runs.progress import Progress, SteadyRate, clock_text


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_chunks_that_compiled_are_left_out_of_the_rate():
    rate = SteadyRate()
    rate.add(1000, 50.0, compiled=True)  # the first chunk: 49 s of compilation
    assert rate.per_second is None and rate.eta_s(5000) is None
    rate.add(1000, 1.0, compiled=False)
    rate.add(1000, 1.0, compiled=False)
    rate.add(500, 20.0, compiled=True)  # a chunk that compiled again: it must not read as 25 steps/s
    assert rate.per_second == 1000.0 and rate.eta_s(3000) == 3.0


def test_off_a_terminal_one_line_per_interval_and_one_at_the_end():
    out, clock = io.StringIO(), FakeClock()
    progress = Progress(True, total_steps=4000, done_steps=0, label="run", num_seeds=2, every_s=30.0, stream=out,
                        clock=clock)
    progress.update(1000, 1000, 40.0, compiled=True, mean_return=float("nan"))  # printed: the first line
    clock.now = 10.0
    progress.update(2000, 1000, 2.0, compiled=False, mean_return=-5.0)  # within 30 s: not printed
    clock.now = 31.0
    progress.update(3000, 1000, 2.0, compiled=False, mean_return=-4.0)  # printed
    clock.now = 35.0
    progress.update(4000, 1000, 2.0, compiled=False, mean_return=-3.0)  # the end: printed
    lines = out.getvalue().splitlines()
    assert len(lines) == 3
    assert lines[0] == "[run] 1,000/4,000 steps per seed · compiling · ETA - · return -"
    # 3000 steps in 6 s after compilation = 500 per seed per second, 1,000 over 2 seeds; 1000 left -> 2 s
    assert lines[1] == "[run] 3,000/4,000 steps per seed · 1,000 env steps/s (all seeds) · ETA 0:00:02 · return -4.0"
    assert lines[2].startswith("[run] 4,000/4,000 steps per seed · 1,000 env steps/s") and "ETA 0:00:00" in lines[2]


def test_progress_false_prints_nothing():
    out = io.StringIO()
    progress = Progress(False, 100, 0, "run", stream=out)
    progress.update(100, 100, 1.0, compiled=False, mean_return=1.0)
    assert out.getvalue() == ""


def test_clock_text():
    assert clock_text(3725.4) == "1:02:05" and clock_text(None) == "-" and clock_text(float("inf")) == "-"


def test_what_is_left_is_the_pace_so_far_over_the_work_still_to_do():
    from isli.runs.progress import remaining

    assert remaining(30.0, 1, 4) == "25% done, about 0:01:30 left"  # 30 s per unit, 3 units to go
    assert remaining(10.0, 0, 4) == "0% done, about - left"  # no pace yet
    assert remaining(99.0, 4, 4) == "100% done"
