"""The machine a run ran on, in words, for its summary and every figure's footer: an absolute time is read only
beside the CPU that made it (two hosts that print one model name can differ in AVX-512)."""
from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_model(cpuinfo: str | Path = "/proc/cpuinfo") -> str | None:
    """The CPU's model name, with "AVX-512" where it has it (two hosts that print one name can differ in it, and
    an absolute time is read only beside its CPU); None where the file is not there (not Linux)."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:
        return None
    names = [line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith("model name")]
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    if not names:
        return None
    return names[0] + (" with AVX-512" if "avx512f" in flags else "")


def machine_description() -> str:
    """What ran this, in words, for every figure's footer: the device, the CPU model, the cores."""
    try:
        import jax

        device = jax.devices()[0]
        kind = device.platform.upper() if device.platform != "gpu" else device.device_kind
    except Exception:  # pragma: no cover - jax always imports in this project
        kind = "CPU"
    cores = os.cpu_count() or 0
    model = cpu_model()
    return f"{kind} · {model + ' · ' if model else ''}{cores}-core {platform.machine()} host"
