"""The package's layers (``[tool.importlinter]`` in pyproject.toml): a lower layer never
imports a higher one, imports inside functions included; and the structure the layout aims
at (no import cycles, no method-name branches outside ``workbench/methods``)."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_layers_contract_is_kept():
    cli = pytest.importorskip("importlinter.cli")
    assert cli.lint_imports(config_filename=str(ROOT / "pyproject.toml")) == 0


def test_the_contract_covers_every_package_and_module():
    """A new module must be placed in a layer (else the contract says nothing of it)."""
    import tomllib

    layers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"][
        "contracts"][0]["layers"]
    named = {n.strip() for layer in layers for n in re.split(r"[|:]", layer)}
    top = {f"workbench.{p.stem if p.is_file() else p.name}"
           for p in (ROOT / "workbench").iterdir()
           if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
    assert top - named == set()


METHOD_NAMES = ("sobol", "morris", "fast", "pce", "montecarlo", "sweep", "form", "sorm",
                "subset", "importance_sampling", "delta", "pawn", "rbd_fast", "shapley")


def test_no_code_outside_methods_compares_a_method_name():
    """Method names are compared only inside workbench/methods: elsewhere a method is what
    its protocol declares (attributes of workbench.methods.Method)."""
    hits = []
    for path in (ROOT / "workbench").rglob("*.py"):
        if "methods" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                names = [n.attr if isinstance(n, ast.Attribute) else getattr(n, "id", "")
                         for n in [node.left, *node.comparators]]
                consts = [n.value for n in [node.left, *node.comparators]
                          if isinstance(n, ast.Constant)]
                if any("method" in str(n) for n in names) and any(
                        c in METHOD_NAMES for c in consts):
                    hits.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert hits == []
