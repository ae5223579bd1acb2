"""The run record's description of the machine that made it (isli.runs.machine.cpu_model)."""
from __future__ import annotations


def test_the_machine_is_named_by_its_cpu_model_and_avx512(tmp_path):
    from isli.runs.machine import cpu_model

    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse2 avx2 avx512f avx512bw\n\n"
                    "processor\t: 1\nmodel name\t: AMD EPYC\nflags\t\t: fpu sse2 avx2 avx512f avx512bw\n")
    assert cpu_model(info) == "AMD EPYC with AVX-512"
    info.write_text("model name\t: Intel(R) Xeon(R) CPU @ 2.20GHz\nflags\t\t: fpu sse2 avx2\n")
    assert cpu_model(info) == "Intel(R) Xeon(R) CPU @ 2.20GHz"
    info.write_text("processor\t: 0\n")  # no model line (some ARM hosts)
    assert cpu_model(info) is None
    assert cpu_model(tmp_path / "absent") is None
