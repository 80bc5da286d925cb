"""Numpydoc coverage of the public API: which public names lack a docstring section.

Walks ``horizon.__all__``, ``horizon.io.__all__`` and the public functions / classes
(and their public methods) of the public modules, and counts the names that

- have no docstring at all,
- take parameters but have no ``Parameters`` section,
- return something (an annotated return other than ``None``, or, unannotated, a
  ``return value`` in the body) but have no ``Returns`` (or ``Yields``) section.

Run: ``python benchmarks/doc_coverage.py [-v]`` (``-v`` lists every failing name).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import sys
import textwrap

MODULES = ["horizon.synthetic", "horizon.metrics", "horizon.reference", "horizon.multi",
           "horizon.plot", "horizon.surface_attributes", "horizon.tiles",
           "horizon.freecurve", "horizon.faults", "horizon.faults_global", "horizon.log",
           "horizon.pipeline",
           "horizon.distributed", "horizon.params", "horizon.trace", "horizon.track",
           "horizon.surface", "horizon.result"]


def _public_names():
    import horizon
    import horizon.io
    seen = {}
    ids = set()

    def add(key, obj):
        if id(obj) not in ids:  # one count per object (horizon.Curve is horizon.result.Curve)
            ids.add(id(obj))
            seen[key] = obj

    for name in horizon.__all__:
        obj = getattr(horizon, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            add(f"horizon.{name}", obj)
    for name in horizon.io.__all__:
        add(f"horizon.io.{name}", getattr(horizon.io, name))
    for modname in MODULES:
        mod = importlib.import_module(modname)
        names = getattr(mod, "__all__", None) or [n for n in vars(mod) if not n.startswith("_")]
        for n in names:
            obj = getattr(mod, n)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and \
                    getattr(obj, "__module__", "").startswith("horizon"):
                if obj.__module__ != modname and n not in getattr(mod, "__all__", ()):
                    continue  # imported helper, counted where it is defined
                add(f"{obj.__module__}.{obj.__qualname__}", obj)
    # public methods of public classes
    for key, obj in list(seen.items()):
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for n, m in vars(obj).items():
                if n.startswith("_"):
                    continue
                if isinstance(m, (staticmethod, classmethod)):
                    m = m.__func__
                if inspect.isfunction(m):
                    add(f"{key}.{n}", m)
                elif isinstance(m, property) and m.fget is not None:
                    # numpydoc documents a property like an attribute: a docstring, no Returns
                    m.fget.__doc_property__ = True
                    add(f"{key}.{n}", m.fget)
    return seen


def _params(obj):
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return [], None
    ps = [p for p in sig.parameters if p not in ("self", "cls")]
    if inspect.isclass(obj) and target is object.__init__:
        ps = []
    return ps, sig.return_annotation


def _returns_value(fn) -> bool:
    """Whether the body of ``fn`` (not of functions nested in it) returns a value."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError, SyntaxError):
        return False
    todo = list(ast.iter_child_nodes(tree.body[0]))
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        todo.extend(ast.iter_child_nodes(node))
    return False


def check(obj):
    """The problems of one object's docstring (an empty list when it is complete)."""
    doc = inspect.getdoc(obj) or ""
    if not doc:
        return ["no docstring"]
    probs = []
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return probs
    ps, ret = _params(obj)
    if inspect.isclass(obj):
        # a class documents its constructor (or its fields) in the class docstring
        initdoc = inspect.getdoc(obj.__init__) if "__init__" in vars(obj) else ""
        doc = doc + "\n" + (initdoc or "")
        if ps and not any(s in doc for s in ("Parameters\n---", "Attributes\n---")):
            probs.append("no Parameters/Attributes")
        return probs
    if getattr(obj, "__doc_property__", False):
        return probs
    if ps and "Parameters\n---" not in doc:
        probs.append("no Parameters")
    noret = ret in (None, "None") or ret is type(None)
    if ret is inspect.Signature.empty:  # no annotation: look for a ``return value``
        noret = not _returns_value(obj)
    if not noret and not any(s in doc for s in ("Returns\n---", "Yields\n---")):
        probs.append("no Returns")
    return probs


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    names = _public_names()
    bad = {k: check(v) for k, v in sorted(names.items())}
    bad = {k: v for k, v in bad.items() if v}
    if "-v" in argv:
        for k, v in bad.items():
            print(f"  {k}: {', '.join(v)}")
    print(f"public names: {len(names)}  complete numpydoc: {len(names) - len(bad)}  "
          f"lacking: {len(bad)}")
    return bad


if __name__ == "__main__":
    main()
