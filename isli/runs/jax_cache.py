"""JAX's persistent compilation cache, on by default: a rerun, a resume or the next job of a sweep
with the same shapes loads its compiled programs from disk instead of compiling them again
(on this 2-core machine a smoke run went from 72 s to 19 s)."""
from __future__ import annotations

import atexit
import json
import os
from pathlib import Path
from typing import NamedTuple

DEFAULT_DIR = Path.home() / ".cache" / "isli" / "jax"
STATS_ENV = "ISLI_JAX_CACHE_STATS"
"""A file path: each process that enables the cache appends one JSON line {pid, requests, hits, compile_s, test}
when it exits."""
TEST_ENV = "ISLI_JAX_CACHE_TEST"
"""The name its line carries as `test` (the test suite sets it to the running test, and CLI children inherit it)."""
REQUESTS, HITS = "/jax/compilation_cache/compile_requests_use_cache", "/jax/compilation_cache/cache_hits"
COMPILE_EVENTS = ("/jax/core/compile/jaxpr_trace_duration", "/jax/core/compile/jaxpr_to_mlir_module_duration",
                  "/jax/core/compile/backend_compile_duration", "/jax/compilation_cache/cache_retrieval_time_sec")
"""What a jitted call costs before it runs: tracing, lowering to MLIR, and XLA's compile or reading it from disk
(the last event is the part of the backend's time spent reading the cache, reported apart, not added)."""
SUMMED_EVENTS = COMPILE_EVENTS[:3]


def enable_compilation_cache() -> Path | None:
    """Point JAX at the cache folder (ISLI_JAX_CACHE overrides it; ISLI_JAX_CACHE=off disables)."""
    import jax

    setting = os.environ.get("ISLI_JAX_CACHE", str(DEFAULT_DIR))
    if setting.lower() in ("off", "0", "false", ""):
        return None
    path = Path(setting)
    path.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    if os.environ.get(STATS_ENV):
        _count_cache_use(Path(os.environ[STATS_ENV]))
    return path


_counts = {REQUESTS: 0, HITS: 0, **{event: 0.0 for event in COMPILE_EVENTS}}
_listening = False


def _count_cache_use(stats_file: Path) -> None:
    """Count this process's compile requests that went to the cache, those it answered and the seconds spent
    compiling (JAX's monitoring events), and append them to `stats_file` at exit. Registered once per process."""
    from jax import monitoring

    global _listening, _stats_file
    if _listening:
        return
    _listening = True

    def on_event(event: str, **_) -> None:
        if event in (REQUESTS, HITS):
            _counts[event] += 1

    def on_duration(event: str, duration: float, **_) -> None:
        if event in COMPILE_EVENTS:
            _counts[event] += duration

    monitoring.register_event_listener(on_event)
    monitoring.register_event_duration_secs_listener(on_duration)
    _stats_file = stats_file
    atexit.register(write_cache_use)


_stats_file: Path | None = None  # the file this process appends its line to, until it has


def write_cache_use() -> None:
    """Append this process's line to its stats file now, once (at exit otherwise): a test worker writes it before
    it reports its end, so the suite's summary, printed by another process, finds it."""
    global _stats_file
    if _stats_file is None:
        return
    stats_file, _stats_file = _stats_file, None
    line = {"pid": os.getpid(), "requests": _counts[REQUESTS], "hits": _counts[HITS],
            "compile_s": round(compile_seconds(), 3), "test": os.environ.get(TEST_ENV),
            **{_short(event): round(_counts[event], 3) for event in COMPILE_EVENTS}}
    with open(stats_file, "a") as out:
        out.write(json.dumps(line) + "\n")


def _short(event: str) -> str:
    return event.rsplit("/", 1)[-1]  # "backend_compile_duration", ...


def compile_seconds() -> float:
    """Seconds this process has spent tracing, lowering, compiling or loading compiled programs so far."""
    return sum(_counts[event] for event in SUMMED_EVENTS)


class CacheUse(NamedTuple):
    processes: int
    requests: int
    hits: int
    compile_s: float
    compile_s_by_test: dict  # {test name: compile seconds of the processes that ran under it}
    compile_s_by_stage: dict  # {"jaxpr_trace_duration" | ... : seconds over every process}


def cache_use(stats_file: Path) -> CacheUse:
    """What the exited processes wrote to `stats_file`, with this process's own counts so far (its compile seconds
    are not split by test: the suite times its own tests itself)."""
    lines = [json.loads(text) for text in stats_file.read_text().splitlines() if text.strip()] \
        if stats_file.exists() else []
    by_test: dict = {}
    for line in lines:
        if line.get("test"):
            by_test[line["test"]] = by_test.get(line["test"], 0.0) + line.get("compile_s", 0.0)
    lines.append({"requests": _counts[REQUESTS], "hits": _counts[HITS], "compile_s": compile_seconds(),
                  **{_short(event): _counts[event] for event in COMPILE_EVENTS}})
    stages = {_short(e): sum(x.get(_short(e), 0.0) for x in lines) for e in COMPILE_EVENTS}
    return CacheUse(len(lines), sum(x["requests"] for x in lines), sum(x["hits"] for x in lines),
                    sum(x.get("compile_s", 0.0) for x in lines), by_test, stages)
