"""Generate docs/api.md, the API reference, from the code.

Run from the repository root::

    .venv/bin/python -m tests.gen_api           # rewrite docs/api.md
    .venv/bin/python -m tests.gen_api --check   # exit 1 if docs/api.md is stale

The page documents every name in ``pps_explore.__all__``, then every direct
submodule or subpackage of ``pps_explore`` that defines ``__all__`` (found
automatically, so a new public package such as ``pps_explore.adapters`` appears
without editing this file). Each entry is the object's signature and its docstring,
verbatim; classes also list the public methods and properties they define
themselves. A name that a submodule re-exports from the top level is shown once,
under ``pps_explore``, and the submodule's entry links to it.
``tests/test_docs.py::test_api_md_is_current`` fails when the page differs from
what this script writes now.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import inspect
import pkgutil
import pprint
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
API_MD = ROOT / "docs" / "api.md"
PACKAGE = "pps_explore"
REGENERATE = ".venv/bin/python -m tests.gen_api"
"""The command that rewrites docs/api.md (run from the repository root)."""

_MAX_REPR = 300
"""Longest value shown for a constant; longer ones are shown by type only."""


class _Raw:
    """An annotation or default shown exactly as its text (no quotes added)."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text


def public_modules() -> list[str]:
    """``pps_explore`` and its direct submodules and subpackages that define ``__all__``."""
    package = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        name = f"{PACKAGE}.{info.name}"
        if hasattr(importlib.import_module(name), "__all__"):
            names.append(name)
    return names


def _clean_default(value: Any) -> Any:
    """A default value whose repr is stable (no memory addresses)."""
    text = repr(value)
    if re.search(r" at 0x[0-9a-f]+", text):
        text = re.sub(r" at 0x[0-9a-f]+", "", text)
    return _Raw(text)


def _clean_annotation(annotation: Any) -> Any:
    if annotation is inspect.Parameter.empty:
        return annotation
    if isinstance(annotation, str):
        return _Raw(annotation)
    return _Raw(inspect.formatannotation(annotation))


def signature(obj: Any, *, drop_first: bool = False) -> str | None:
    """``(params) -> return``, with string annotations unquoted; ``None`` if unavailable.

    Args:
        obj: A function, method or class.
        drop_first: Drop the first parameter (``self`` / ``cls`` of an unbound method).
    """
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    params = list(sig.parameters.values())
    if drop_first and params:
        params = params[1:]
    empty = inspect.Parameter.empty
    params = [
        p.replace(
            annotation=_clean_annotation(p.annotation),
            default=p.default if p.default is empty else _clean_default(p.default),
        )
        for p in params
    ]
    ret = sig.return_annotation
    if inspect.isclass(obj):
        ret = inspect.Signature.empty
    sig = sig.replace(parameters=params, return_annotation=_clean_annotation(ret))
    return str(sig)


def _wrap_signature(prefix: str, sig: str, width: int = 96) -> str:
    """One line if it fits, else one parameter per line (as ruff format would)."""
    line = f"{prefix}{sig}"
    if len(line) <= width:
        return line
    # Split the top-level parameter list of "(...) -> ret".
    depth, start, parts, close = 0, 1, [], None
    for i, ch in enumerate(sig):
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
            if depth == 0:
                parts.append(sig[start:i])
                close = i
                break
        elif ch == "," and depth == 1:
            parts.append(sig[start:i])
            start = i + 1
    if close is None:  # pragma: no cover - malformed signature text
        return line
    params = [p.strip() for p in parts if p.strip()]
    body = "".join(f"    {p},\n" for p in params)
    return f"{prefix}(\n{body}){sig[close + 1 :]}"


def _attribute_docs(module_name: str) -> dict[str, str]:
    """Attribute docstrings (a string literal right after ``NAME = ...``) of a module."""
    module = importlib.import_module(module_name)
    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError):
        return {}
    docs: dict[str, str] = {}
    body = tree.body
    for node, nxt in zip(body, body[1:], strict=False):
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
        elif isinstance(node, ast.AnnAssign):
            target = node.target
        else:
            continue
        if not isinstance(target, ast.Name):
            continue
        if (
            isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            docs[target.id] = inspect.cleandoc(nxt.value.value)
    return docs


def _import_source(module_name: str, name: str) -> str | None:
    """The module a name is imported from in ``module_name`` (``from X import name``)."""
    module = importlib.import_module(module_name)
    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError):
        return None
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if any((alias.asname or alias.name) == name for alias in node.names):
                return node.module
    return None


def constant_doc(module_name: str, name: str) -> str | None:
    """The attribute docstring of a constant, following re-exports to its definition."""
    seen: set[str] = set()
    current: str | None = module_name
    while current and current not in seen:
        seen.add(current)
        doc = _attribute_docs(current).get(name)
        if doc:
            return doc
        current = _import_source(current, name)
    return None


def _fence(text: str, lang: str) -> str:
    ticks = "```"
    while ticks in text:
        ticks += "`"
    return f"{ticks}{lang}\n{text}\n{ticks}\n"


def slug(heading: str) -> str:
    """GitHub's anchor for a heading text."""
    text = heading.strip().lower().replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _own_members(cls: type) -> Iterator[tuple[str, Any]]:
    """Public methods, class/static methods and properties a class defines itself."""
    fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    for name, member in vars(cls).items():
        if name.startswith("_") or name in fields:
            continue
        if isinstance(member, property | classmethod | staticmethod) or inspect.isfunction(member):
            yield name, member


def _doc_block(obj: Any) -> str:
    doc = inspect.getdoc(obj)
    return _fence(doc, "text") if doc else "*(no docstring)*\n"


def render_member(name: str, member: Any) -> str:
    """One method or property of a class, as Markdown."""
    if isinstance(member, property):
        func = member.fget
        sig = signature(func, drop_first=True) if func is not None else None
        ret = sig.split(" -> ", 1)[1] if sig and " -> " in sig else None
        head = f"@property\n{name}" + (f" -> {ret}" if ret else "")
        return _fence(head, "python") + "\n" + _doc_block(member)
    if isinstance(member, classmethod | staticmethod):
        func = member.__func__
        decorator = "@classmethod" if isinstance(member, classmethod) else "@staticmethod"
        sig = signature(func, drop_first=isinstance(member, classmethod)) or "(...)"
        head = f"{decorator}\n" + _wrap_signature(f"def {name}", sig)
        return _fence(head, "python") + "\n" + _doc_block(func)
    sig = signature(member, drop_first=True) or "(...)"
    return _fence(_wrap_signature(f"def {name}", sig), "python") + "\n" + _doc_block(member)


def render_object(module_name: str, name: str, obj: Any) -> str:
    """The body of one public name: signature (or value) and docstring."""
    out: list[str] = []
    if inspect.isclass(obj):
        bases = [b for b in obj.__bases__ if b is not object]
        is_protocol = getattr(obj, "_is_protocol", False)
        sig = None if is_protocol else signature(obj)
        head = _wrap_signature(f"class {name}", sig) if sig else f"class {name}"
        if is_protocol:  # a structural type: its attributes are part of the contract
            annotations = vars(obj).get("__annotations__", {})
            fields = [f"    {k}: {_clean_annotation(v)!r}" for k, v in annotations.items()]
            head = "\n".join([f"class {name}(Protocol):", *fields]) if fields else head
        out.append(_fence(head, "python") + "\n")
        if bases:
            names = ", ".join(
                f"`{b.__name__}`"
                if b.__module__ == "builtins"
                else f"`{b.__module__}.{b.__qualname__}`"
                for b in bases
            )
            out.append(f"Bases: {names}\n\n")
        out.append(_doc_block(obj))
        for member_name, member in _own_members(obj):
            out.append(f"\n#### `{name}.{member_name}`\n\n")
            out.append(render_member(member_name, member))
        return "".join(out)
    if inspect.isfunction(obj) or inspect.isbuiltin(obj) or callable(obj):
        sig = signature(obj) or "(...)"
        out.append(_fence(_wrap_signature(f"def {name}", sig), "python") + "\n")
        out.append(_doc_block(obj))
        return "".join(out)
    # A constant: its value (if short and stable) and its attribute docstring.
    if name == "__version__":
        out.append(_fence("__version__: str", "python") + "\n")
        out.append(
            _fence(
                "The installed version of pps-explore (importlib.metadata; "
                '"0.0.0+unknown" when run from a source tree that is not installed).',
                "text",
            )
        )
        return "".join(out)
    value = pprint.pformat(obj, width=96, sort_dicts=False)
    type_name = type(obj).__name__
    if len(value) <= _MAX_REPR and " at 0x" not in value:
        indent = " " * (len(name) + len(type_name) + 5)
        value = value.replace("\n", "\n" + indent)
        out.append(_fence(f"{name}: {type_name} = {value}", "python"))
    else:
        out.append(_fence(f"{name}: {type_name}", "python"))
    doc = constant_doc(module_name, name)
    out.append("\n" + _fence(doc, "text") if doc else "")
    return "".join(out)


def render() -> str:
    """The text of docs/api.md as the code defines it now."""
    modules = public_modules()
    top = importlib.import_module(PACKAGE)
    top_objects = {id(getattr(top, n)): n for n in top.__all__}
    parts = [
        "# API reference\n\n",
        f"<!-- Generated by `{REGENERATE}` from the code; do not edit by hand. -->\n\n",
        "Generated from the code by `tests/gen_api.py`: every name in `pps_explore.__all__`, "
        "then every public\nsubpackage or module of `pps_explore` that defines `__all__`. "
        "Each entry is the signature and the\ndocstring, verbatim. After changing a public "
        "name or its docstring, regenerate this page from the\nrepository root with\n\n",
        _fence(REGENERATE, "bash"),
        "\n`tests/test_docs.py` fails while this page differs from what that command writes. "
        "For a guided\ntour see [getting-started.md](getting-started.md); for the math, "
        "[method.md](method.md).\n\n",
        "Importing `pps_explore` only registers the environments; the other names (and with "
        "them JAX, Minari\nand PIQP) are imported on first use.\n\n",
        "## Contents\n\n",
    ]
    sections: list[str] = []
    for module_name in modules:
        module = importlib.import_module(module_name)
        names = sorted(module.__all__, key=lambda n: (n.startswith("_"), n.lower()))
        title = f"`{module_name}`"
        parts.append(f"- [{title}](#{slug(title)}): ")
        links = []
        body = [f"## {title}\n\n"]
        doc = inspect.getdoc(module)
        if doc:
            body.append(_fence(doc, "text") + "\n")
        for name in names:
            obj = getattr(module, name)
            full = f"{module_name}.{name}"
            heading = f"`{full}`"
            links.append(f"[`{name}`](#{slug(heading)})")
            body.append(f"### {heading}\n\n")
            top_name = top_objects.get(id(obj)) if module_name != PACKAGE else None
            if top_name is not None and not isinstance(obj, int | float | str | bytes):
                target = f"`{PACKAGE}.{top_name}`"
                body.append(f"The same object as [{target}](#{slug(target)}).\n\n")
                continue
            body.append(render_object(module_name, name, obj) + "\n")
        parts.append(", ".join(links) + "\n")
        sections.append("".join(body))
    parts.append("\n")
    text = "".join(parts) + "".join(sections)
    return text.rstrip("\n") + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write docs/api.md, or with ``--check`` report whether it is current."""
    parser = argparse.ArgumentParser(prog="python -m tests.gen_api", description=__doc__)
    parser.add_argument(
        "--check", action="store_true", help="exit 1 if docs/api.md is stale, write nothing"
    )
    args = parser.parse_args(argv)
    text = render()
    current = API_MD.read_text(encoding="utf-8") if API_MD.exists() else ""
    if args.check:
        if current != text:
            print(f"docs/api.md is stale; regenerate it with: {REGENERATE}", file=sys.stderr)
            return 1
        print("docs/api.md is current")
        return 0
    if current != text:
        API_MD.write_text(text, encoding="utf-8")
        print(f"wrote {API_MD.relative_to(ROOT)}")
    else:
        print(f"{API_MD.relative_to(ROOT)} is already current")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
