"""Every labelled equation of the paper has exactly one home: one function whose docstring opens with
`paper eq. <label>` (so `grep -rn "eq. <label>" isli/` finds one def), and no other text says it that way."""
from __future__ import annotations

import ast
import re

from conftest import ROOT

# the paper's \label{eq:...} names, in its order
LABELS = ("flock_dynamics", "com_disp", "cohesion_energy", "align_energy", "avoid_energy", "prober_neigh",
          "force_model", "counting", "quantified_interactions", "ratio", "softmax", "mixture", "mli_rew", "ld_rew",
          "as_rew", "reward_total")


def _homes() -> dict:
    homes: dict = {}
    for path in sorted((ROOT / "isli").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                match = re.match(r"paper eq\. (\w+)", ast.get_docstring(node) or "")
                if match:
                    homes.setdefault(match.group(1), []).append(f"{path.relative_to(ROOT)}:{node.name}")
    return homes


def test_every_labelled_equation_has_exactly_one_function():
    homes = _homes()
    assert {label: homes.get(label, []) for label in LABELS if len(homes.get(label, [])) != 1} == {}
    assert set(homes) == set(LABELS), set(homes) ^ set(LABELS)  # no docstring names an equation the paper lacks


def test_a_grep_for_an_equation_finds_its_one_def():
    for label in LABELS:
        lines = [line for path in (ROOT / "isli").rglob("*") if path.is_file() and path.suffix in (".py", ".md")
                 for line in path.read_text().splitlines() if f"eq. {label}" in line]
        assert len(lines) == 1 and '"""paper eq.' in lines[0], (label, lines)
