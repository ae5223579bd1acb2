"""isli/models/PARAMS.md holds the current output of bench/param_counts.py (counted with eval_shape)."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_params_md_is_current():
    spec = importlib.util.spec_from_file_location("param_counts", ROOT / "bench" / "param_counts.py")
    param_counts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(param_counts)
    text = (ROOT / "isli" / "models" / "PARAMS.md").read_text()
    for preset in ("paper", "cpu"):
        assert param_counts.table(preset) in text, f"PARAMS.md is stale for preset {preset}: rerun the script"
    # The table is at the paper size of the S5 stack.
    assert "d_model=256 x 4 layers" in param_counts.table("paper")
