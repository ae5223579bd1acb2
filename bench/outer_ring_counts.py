"""How many files a training and an evaluation command pass through, and how many places write r_p and push_cap.

    python bench/outer_ring_counts.py [--root CHECKOUT]

For a checkout (this one by default; an earlier commit's through `git worktree add`), it prints:
- the config files each command's defaults list visits (Hydra's own `--info defaults`, the yaml files of the
  repository's conf/ and the structured schemas registered in code, Hydra's own nodes left out);
- the isli modules in each command's static import closure (the imports inside functions too, as a reader
  following the code would);
- the places that set r_p or push_cap (a yaml key, a field's default, a `replace(r_p=...)`), in isli/ and conf/.
"""
from __future__ import annotations

import argparse
import ast
import os
import re
import subprocess
import sys
from pathlib import Path

COMMANDS = {"train": ("isli.train", ["+arch=tgr"]), "evaluate": ("isli.evaluate", ["run=trained/runs/x"])}


def defaults_list(root: Path, module: str, overrides: list[str]) -> list[str]:
    """The config paths of the command's defaults list, Hydra's own nodes left out."""
    out = subprocess.run([sys.executable, "-m", module, *overrides, "--info", "defaults"], cwd=root,
                         capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, PYTHONPATH=str(root), JAX_PLATFORMS="cpu"))
    rows = [line.split("|")[1].strip() for line in out.stdout.splitlines() if line.startswith("| ")]
    return [row for row in rows[1:] if row and not row.startswith("hydra/")]


def import_closure(root: Path, module: str) -> list[str]:
    """The isli modules that `python -m module` can import: every `import` statement of an isli module, at its top
    or inside a function, followed through the isli package. An imported name that is a module counts, and so does
    a name that a package loads on first use (its `_HOMES` table), imported or read as an attribute of the package."""
    seen, todo = set(), [f"{module}.__main__"]
    while todo:
        name = todo.pop()
        path = _source(root, name)
        if name not in seen and path is not None:
            seen.add(name)
            todo += _imports_of(root, name, path)
    return sorted(seen)


def _imports_of(root: Path, name: str, path: Path) -> list[str]:
    """What one module names: its packages (they run their __init__), its imports and its packages' attributes."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text())
    named, aliases = ([name.rpartition(".")[0]] if "." in name else []), {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            named += [alias.name for alias in node.names]
            aliases.update({alias.asname or alias.name: alias.name for alias in node.names})
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            named += [base, *(_home(root, base, alias.name) for alias in node.names)]
            aliases.update({alias.asname or alias.name: f"{base}.{alias.name}" for alias in node.names})
    return named + [_home(root, aliases[node.value.id], node.attr) for node in ast.walk(tree)
                    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases]


def _home(root: Path, package: str, name: str) -> str:
    """The module that `from package import name` loads: package.name, or the module its `_HOMES` names."""
    init = _source(root, package)
    if init is not None and init.name == "__init__.py":
        for node in ast.parse(init.read_text()).body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "_HOMES" for t in node.targets):
                homes = ast.literal_eval(node.value)
                if name in homes:
                    return f"{package}.{homes[name]}"
    return f"{package}.{name}"


def _source(root: Path, name: str) -> Path | None:
    if name.split(".")[0] != "isli":
        return None
    base = root.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def writes_of_contact_radius(root: Path) -> list[str]:
    """path:line of every place in isli/ and conf/ that sets r_p or push_cap: a yaml key, a field's default, a
    keyword argument (`replace(r_p=...)`) or a dict entry holding a number. A record that copies `params.r_p` reads
    it and sets nothing."""
    hits = []
    for path in sorted(root.glob("conf/**/*.yaml")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if re.match(r"\s*(r_p|push_cap)\s*:", line):
                hits.append(f"{path.relative_to(root)}:{number}: {line.strip()[:70]}")
    for path in sorted(root.glob("isli/**/*.py")):
        text = path.read_text()
        for node in ast.walk(ast.parse(text)):
            if _sets_contact_radius(node):
                hits.append(f"{path.relative_to(root)}:{node.lineno}: "
                            f"{text.splitlines()[node.lineno - 1].strip()[:70]}")
    return hits


NAMES = {"r_p", "push_cap"}


def _sets_contact_radius(node) -> bool:
    if isinstance(node, ast.AnnAssign):
        return isinstance(node.target, ast.Name) and node.target.id in NAMES
    if isinstance(node, ast.keyword):
        return node.arg in NAMES and not _copies_parameter(node.value)
    if isinstance(node, ast.Dict):
        return any(isinstance(key, ast.Constant) and key.value in NAMES and _is_a_value(value)
                   for key, value in zip(node.keys, node.values))
    return False


def _is_a_value(value) -> bool:
    """A number or None set under the key (not a text about it, not a copy of a parameter's value)."""
    return isinstance(value, ast.Constant) and not isinstance(value.value, str) or (
        isinstance(value, ast.UnaryOp) and isinstance(value.operand, ast.Constant))


def _copies_parameter(value) -> bool:
    """`params.r_p`, or a number type applied to it (`float(params.r_p)`): a copy, not a setting."""
    if isinstance(value, ast.Call) and len(value.args) == 1 and not value.keywords:
        func = value.func.attr if isinstance(value.func, ast.Attribute) else getattr(value.func, "id", "")
        value = value.args[0] if func in {"float", "float32", "float64", "asarray", "array"} else value
    return isinstance(value, ast.Attribute) and value.attr in NAMES


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    parser.add_argument("--list", action="store_true", help="print the files and lines, not only their counts")
    args = parser.parse_args(argv)
    root = args.root.resolve()
    commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print(f"checkout {root.name} at {commit}")
    for name, (module, overrides) in COMMANDS.items():
        configs = defaults_list(root, module, overrides)
        files = [c for c in configs if (root / "conf" / f"{c}.yaml").is_file()]
        modules = import_closure(root, module)
        print(f"{name}: {len(configs)} config nodes ({len(files)} yaml files in conf/, "
              f"{len(configs) - len(files)} registered schemas), {len(modules)} isli modules in its import closure")
        if args.list:
            print("  configs: " + ", ".join(configs))
            print("  modules: " + ", ".join(modules))
    writes = writes_of_contact_radius(root)
    print(f"places that set r_p or push_cap: {len(writes)}")
    if args.list:
        print("\n".join(f"  {hit}" for hit in writes))


if __name__ == "__main__":
    main()
