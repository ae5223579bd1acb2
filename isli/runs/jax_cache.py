"""JAX's persistent compilation cache, on by default: a rerun, a resume or the next job of a sweep
with the same shapes loads its compiled programs from disk instead of compiling them again
(on this 2-core machine a smoke run went from 72 s to 19 s)."""
from __future__ import annotations

import atexit
import json
import os
from pathlib import Path

DEFAULT_DIR = Path.home() / ".cache" / "isli" / "jax"
STATS_ENV = "ISLI_JAX_CACHE_STATS"
"""A file path: each process that enables the cache appends one JSON line {pid, requests, hits} when it exits."""
REQUESTS, HITS = "/jax/compilation_cache/compile_requests_use_cache", "/jax/compilation_cache/cache_hits"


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


_counts = {REQUESTS: 0, HITS: 0}
_listening = False


def _count_cache_use(stats_file: Path) -> None:
    """Count this process's compile requests that went to the cache and those it answered (JAX's monitoring
    events), and append them to `stats_file` at exit. Registered once per process."""
    from jax import monitoring

    global _listening
    if _listening:
        return
    _listening = True

    def on_event(event: str, **_) -> None:
        if event in (REQUESTS, HITS):
            _counts[event] += 1

    def write() -> None:
        line = {"pid": os.getpid(), "requests": _counts[REQUESTS], "hits": _counts[HITS]}
        with open(stats_file, "a") as out:
            out.write(json.dumps(line) + "\n")

    monitoring.register_event_listener(on_event)
    atexit.register(write)


def cache_use(stats_file: Path) -> tuple[int, int, int]:
    """(processes, compile requests, cache hits): the lines of `stats_file` that exited processes wrote, and this
    process's own counts so far."""
    lines = [json.loads(text) for text in stats_file.read_text().splitlines() if text.strip()] \
        if stats_file.exists() else []
    lines.append({"requests": _counts[REQUESTS], "hits": _counts[HITS]})
    return len(lines), sum(x["requests"] for x in lines), sum(x["hits"] for x in lines)
