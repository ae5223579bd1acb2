"""bench/outer_ring_counts.py: the static import closure of a command (the imports inside functions, the names a
package loads on first use) and the places that set r_p or push_cap, on a small tree made here."""
from __future__ import annotations

import importlib.util

from conftest import ROOT

TREE = {
    "isli/__init__.py": "",
    "isli/env/__init__.py": '_HOMES = {"make_params": "config", "step": "core"}\n',
    "isli/env/config.py": "r_p: float = 0.15\nLIMITS = {'push_cap': 'a text, not a value'}\n",
    "isli/env/core.py": "def step(params):\n    return params.replace(r_p=0.0)\n",
    "isli/env/unused.py": "import isli.train.cli\n",
    "isli/train/__init__.py": "",
    "isli/train/__main__.py": "from .cli import main\n",
    "isli/train/cli.py": ("from isli.env import make_params\n\ndef main():\n    from isli import env as e\n"
                          "    record = {'r_p': float(params.r_p)}\n    return e.step(make_params())\n"),
    "conf/env/base.yaml": "r_p: 0.3\npush_cap: null\nsensing_radius: 2.0\n",
}


def _counts():
    spec = importlib.util.spec_from_file_location("outer_ring_counts", ROOT / "bench" / "outer_ring_counts.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _tree(tmp_path):
    for name, text in TREE.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path


def test_the_closure_follows_function_imports_and_first_use_names_and_nothing_unimported(tmp_path):
    closure = _counts().import_closure(_tree(tmp_path), "isli.train")
    assert closure == ["isli", "isli.env", "isli.env.config", "isli.env.core", "isli.train", "isli.train.__main__",
                       "isli.train.cli"]  # isli.env.unused is never imported


def test_a_setting_is_a_key_a_default_or_a_keyword_and_a_copy_or_a_text_is_not(tmp_path):
    writes = _counts().writes_of_contact_radius(_tree(tmp_path))
    assert [hit.split(": ")[0] for hit in writes] == ["conf/env/base.yaml:1", "conf/env/base.yaml:2",
                                                       "isli/env/config.py:1", "isli/env/core.py:2"]
