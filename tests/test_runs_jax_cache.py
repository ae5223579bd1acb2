"""isli.runs.jax_cache: the persistent compilation cache, and the count of what it answered."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT
from isli.runs.jax_cache import cache_use

PROGRAM = """
import jax, jax.numpy as jnp
from isli.runs.jax_cache import enable_compilation_cache
enable_compilation_cache()
jax.jit(lambda x: jnp.sin(x) * 3.0 + x)(jnp.arange(4.0)).block_until_ready()
"""


def test_a_second_process_loads_the_program_the_first_compiled_and_both_are_counted(tmp_path):
    stats = tmp_path / "use.jsonl"
    env = dict(os.environ, JAX_PLATFORMS="cpu", ISLI_JAX_CACHE=str(tmp_path / "cache"), ISLI_JAX_CACHE_STATS=str(stats),
               PYTHONPATH=str(ROOT), ISLI_JAX_CACHE_TEST="the test")
    for _ in range(2):
        subprocess.run([sys.executable, "-c", PROGRAM], env=env, check=True, timeout=120)
    cold, warm = [json.loads(line) for line in stats.read_text().splitlines()]
    assert cold["requests"] >= 1 and cold["hits"] == 0  # a cold cache: compiled, and written to disk
    assert os.listdir(tmp_path / "cache")
    assert warm["requests"] == warm["hits"] == cold["requests"]  # the same programs, every one loaded
    # the seconds before the program runs: traced and compiled cold, traced and read from disk warm
    assert cold["jaxpr_trace_duration"] > 0 and cold["backend_compile_duration"] > 0
    assert cold["cache_retrieval_time_sec"] == 0 < warm["cache_retrieval_time_sec"] <= warm["backend_compile_duration"]
    summed = ("jaxpr_trace_duration", "jaxpr_to_mlir_module_duration", "backend_compile_duration")
    assert cold["compile_s"] == pytest.approx(sum(cold[k] for k in summed), abs=2e-3)  # the cache read is not added
    use = cache_use(stats)
    assert use.processes == 3 and use.hits >= warm["hits"] and use.requests >= cold["requests"] + warm["requests"]
    assert use.compile_s_by_test == {"the test": pytest.approx(cold["compile_s"] + warm["compile_s"])}
    assert use.compile_s >= cold["compile_s"] + warm["compile_s"]
