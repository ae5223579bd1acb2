"""bench/kernel_profile.py names each XLA:CPU kernel by parsing the compiled HLO text: the source operation from
its metadata, and its output shape (inside the env's loops every op_name reads `closed_call`, so the shape is
what tells the per-pair kernels from the per-agent ones)."""
from __future__ import annotations

import importlib.util

HLO = """\
  %subtract_multiply_fusion = f32[4096,105]{1,0} fusion(f32[4096,105]{1,0} %p0), kind=kLoop, metadata={op_name="jit(rollout)/while/body/closed_call/mul" source_file="x.py"}
  ynn_fusion.4 = f32[4096,15]{1,0} fusion(f32[4096,105]{1,0} %a, f32[105,15]{1,0} %b), kind=kCustom
  %while.7 = (f32[4096,15,2]{2,1,0}, s32[]) while((f32[4096,15,2]{2,1,0}, s32[]) %t), condition=%cond, body=%body
  %reduce.3 = f32[] reduce(f32[8]{0} %x, f32[] %zero), metadata={op_name="jit(loss)/transpose(jvp(TGREncoder))/rn/reduce_sum"}
  %rng-bits.1 = u32[4096,50]{1,0} rng-bit-generator(u32[4]{0} %state)
"""


def _kernel_profile(monkeypatch):
    from conftest import ROOT

    monkeypatch.syspath_prepend(str(ROOT / "bench"))  # its sibling `machine`, as when run as a script
    spec = importlib.util.spec_from_file_location("kernel_profile", ROOT / "bench" / "kernel_profile.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_each_kernel_is_named_by_its_output_shape_tuples_by_their_first(monkeypatch):
    shapes = _kernel_profile(monkeypatch).kernel_shapes(HLO)
    assert shapes == {"subtract_multiply_fusion": "f32[4096,105]", "ynn_fusion.4": "f32[4096,15]",
                      "while.7": "f32[4096,15,2]", "reduce.3": "f32[]", "rng-bits.1": "u32[4096,50]"}


def test_each_kernel_is_named_by_its_source_operation_without_the_jit_prefix(monkeypatch):
    sources = _kernel_profile(monkeypatch).kernel_sources(HLO)
    assert sources == {"subtract_multiply_fusion": "while/body/closed_call/mul",
                       "reduce.3": "transpose(jvp(TGREncoder))/rn/reduce_sum"}
