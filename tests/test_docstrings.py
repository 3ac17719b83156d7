"""Every public name has a docstring.

A public name is a function or class listed in its module's ``__all__``, and the public
(no leading underscore) methods and properties of such a class. Modules whose file name
starts with ``_`` (other than ``__init__.py``) are private and not checked. Two kinds of
method are exempt, since the framework that calls them fixes their meaning: the rule
callbacks of a lark ``Transformer`` subclass (the class docstring says so once) and
pydantic ``field_validator``/``model_validator`` methods.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).parents[1] / "src" / "mlncla"
VALIDATORS = {"field_validator", "model_validator"}

Definition = ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef


def _name(node: ast.expr) -> str | None:
    """The last dotted component of ``node``: ``lark.Transformer[X, Y]`` is ``Transformer``,
    ``field_validator("x")`` is ``field_validator``."""
    match node:
        case ast.Name(id=name):
            return name
        case ast.Attribute(attr=name):
            return name
        case ast.Subscript(value=value) | ast.Call(func=value):
            return _name(value)
    return None


def _exported(tree: ast.Module) -> set[str]:
    for node in tree.body:
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets = [node.target]
        else:
            continue
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            assert node.value is not None
            return set(ast.literal_eval(node.value))
    return set()


def _is_validator(method: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    return any(_name(d) in VALIDATORS for d in method.decorator_list)


def missing_docstrings(root: Path = SRC) -> list[str]:
    """``path:line Name`` (or ``Class.method``) of each public name without a docstring."""
    missing = []
    for path in sorted(root.rglob("*.py")):
        if path.name.startswith("_") and path.name != "__init__.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        exported = _exported(tree)
        where = path.relative_to(root.parent)
        for node in tree.body:
            if not isinstance(node, Definition) or node.name not in exported:
                continue
            if ast.get_docstring(node) is None:
                missing.append(f"{where}:{node.lineno} {node.name}")
            if not isinstance(node, ast.ClassDef):
                continue
            if any(_name(base) == "Transformer" for base in node.bases):
                continue
            for method in node.body:
                if (
                    isinstance(method, ast.FunctionDef | ast.AsyncFunctionDef)
                    and not method.name.startswith("_")
                    and not _is_validator(method)
                    and ast.get_docstring(method) is None
                ):
                    missing.append(f"{where}:{method.lineno} {node.name}.{method.name}")
    return missing


def test_every_public_name_has_a_docstring() -> None:
    missing = missing_docstrings()
    print("\n".join(missing))
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_the_scan_finds_what_it_should(tmp_path: Path) -> None:
    # A scan that found nothing anywhere would pass the test above for the wrong reason.
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "module.py").write_text(
        '__all__ = ["Public", "Rules", "documented", "undocumented"]\n'
        "class Public:\n"
        "    def method(self): pass\n"
        "    def _private(self): pass\n"
        "    @field_validator('x')\n"
        "    def check(cls, v): return v\n"
        'def documented():\n    """Yes."""\n'
        "def undocumented(): pass\n"
        "def unexported(): pass\n"
        "class Rules(Transformer[int, int]):\n"
        '    """Callbacks."""\n'
        "    def rule(self, children): pass\n",
        encoding="utf-8",
    )
    (package / "_private.py").write_text('__all__ = ["f"]\ndef f(): pass\n', encoding="utf-8")
    assert missing_docstrings(package) == [
        "pkg/module.py:2 Public",
        "pkg/module.py:3 Public.method",
        "pkg/module.py:9 undocumented",
    ]
