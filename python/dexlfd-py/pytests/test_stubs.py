import ast
import inspect
from pathlib import Path

import dexlfd
from dexlfd import _native

PKG = Path(dexlfd.__file__).parent


def stub_names(name):
    tree = ast.parse((PKG / name).read_text())
    names = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            names[node.name] = set()
        elif isinstance(node, ast.ImportFrom):
            for a in node.names:
                names[a.asname or a.name] = set()
        elif isinstance(node, ast.AnnAssign):
            names[node.target.id] = set()
    return names


def test_the_stubs_declare_the_whole_public_api():
    pkg = stub_names("__init__.pyi")
    assert set(dexlfd.__all__) <= set(pkg), set(dexlfd.__all__) - set(pkg)
    native = stub_names("_native.pyi")
    for name, obj in vars(_native).items():
        if name.startswith("_"):
            continue
        assert name in native, f"_native.{name} is missing from _native.pyi"
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            methods = {m for m in vars(obj) if not m.startswith("_")}
            assert methods <= native[name], (name, methods - native[name])
