"""JAX's persistent compilation cache, on by default: a rerun, a resume or the next job of a sweep
with the same shapes loads its compiled programs from disk instead of compiling them again
(on this 2-core machine a smoke run went from 72 s to 19 s)."""
from __future__ import annotations

import os
from pathlib import Path

DEFAULT_DIR = Path.home() / ".cache" / "isli" / "jax"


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
    return path
