"""isli.runs.jax_cache: the persistent compilation cache, and the count of what it answered."""
from __future__ import annotations

import json
import os
import subprocess
import sys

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
               PYTHONPATH=str(ROOT))
    for _ in range(2):
        subprocess.run([sys.executable, "-c", PROGRAM], env=env, check=True, timeout=120)
    cold, warm = [json.loads(line) for line in stats.read_text().splitlines()]
    assert cold["requests"] >= 1 and cold["hits"] == 0  # a cold cache: compiled, and written to disk
    assert os.listdir(tmp_path / "cache")
    assert warm["requests"] == warm["hits"] == cold["requests"]  # the same programs, every one loaded
    processes, requests, hits = cache_use(stats)
    assert processes == 3 and hits >= warm["hits"] and requests >= cold["requests"] + warm["requests"]
