"""The Python package's structure, read from its source with ``ast`` (nothing is imported):

- no import cycle among ``parapose`` modules, counting imports inside functions (a function-level
  import is a cycle postponed, not broken); imports under ``if TYPE_CHECKING:`` are exempt (they
  never run: they name a type for the checker, as a result type named by the module that draws it);
- no private name (``_x``) imported from another module, absolute or relative (the extension module
  ``parapose._core`` and the package-private module ``parapose._arrays`` may be imported, their
  public names too);
- no file over 600 lines unless the allow-list below names it with its reason;
- every ``parapose.<name>`` and ``from parapose import <name>`` that README.md and docs/*.md show in
  their code blocks resolves;
- every path ARCHITECTURE.md names exists, and it has a row for every subpackage and Rust folder.
"""

from __future__ import annotations

import ast
import fnmatch
import importlib
import os
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "python" / "parapose"

MAX_LINES = 600
LONG_FILES_ALLOWED: dict[str, str] = {
    "python/parapose/_core.pyi": "the extension's whole Python surface in one stub, as stubtest checks it "
    "against the build: a function, class or TypedDict per name, nothing else",
}
"""Files over ``MAX_LINES`` allowed (path relative to the repository), each with its reason."""
CHECKED_FOR_LENGTH = (
    *PACKAGE.rglob("*.py"),
    *PACKAGE.rglob("*.pyi"),
    *(ROOT / "tests").rglob("*.py"),
    *(ROOT / "benches").glob("*.py"),
    *(ROOT / "examples").glob("*.py"),
)
"""The Python files the line limit applies to: the package, its stub, the tests, benches and examples."""


@dataclass(frozen=True)
class Import:
    """One imported name: ``module`` is the dotted module it comes from, ``name`` the name taken
    from it (``None`` for ``import module``), ``line`` where the import statement is."""

    importer: str
    module: str
    name: str | None
    line: int
    type_checking: bool


def module_name(path: Path) -> str:
    parts = ["parapose", *path.relative_to(PACKAGE).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES: dict[str, Path] = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
EXTENSION = "parapose._core"
"""The compiled extension: a leaf of the graph (it imports no ``parapose`` module)."""


def is_package(module: str) -> bool:
    return MODULES[module].name == "__init__.py"


def imports_of(module: str) -> list[Import]:
    """Every import statement of ``module`` wherever it stands (top level, function, class,
    ``if TYPE_CHECKING``), its relative modules resolved."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    package = module if is_package(module) else module.rpartition(".")[0]
    typing_only = {
        id(inner)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and ast.unparse(node.test) in {"TYPE_CHECKING", "typing.TYPE_CHECKING"}
        for statement in node.body
        for inner in ast.walk(statement)
    }
    found: list[Import] = []
    for node in ast.walk(tree):
        typing = id(node) in typing_only
        if isinstance(node, ast.Import):
            found += [Import(module, alias.name, None, node.lineno, typing) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            found += [Import(module, source, alias.name, node.lineno, typing) for alias in node.names]
    return found


def module_edges(module: str) -> set[str]:
    """The ``parapose`` modules that running ``module`` imports, at once or in a function: the
    module named, or the submodule when the imported name is one. Imports under ``TYPE_CHECKING``
    are left out: they never run (every module has ``from __future__ import annotations``), they
    only name types for the checker."""
    targets: set[str] = set()
    for imp in imports_of(module):
        if imp.type_checking:
            continue
        candidate = f"{imp.module}.{imp.name}" if imp.name else None
        if candidate == EXTENSION or imp.module == EXTENSION:
            continue
        if candidate in MODULES:
            targets.add(candidate)
        elif imp.module in MODULES:
            targets.add(imp.module)
    targets.discard(module)
    return targets


def find_cycles() -> list[list[str]]:
    """The strongly connected components of the import graph with more than one module (Tarjan)."""
    graph = {m: sorted(module_edges(m)) for m in MODULES}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in graph:
        if node not in index:
            visit(node)
    return components


def test_the_import_graph_is_read() -> None:
    # the reader sees the package: a guard that reads nothing passes vacuously
    assert "parapose.cli.main" in MODULES
    assert "parapose.errors" in module_edges("parapose.cli.main") | {
        target for m in MODULES for target in module_edges(m)
    }


def test_every_import_of_the_package_names_what_exists() -> None:
    # a module moved without its importers updated: only a function-level import shows it, late
    public = set(importlib.import_module("parapose").__all__)
    missing = []
    for module in MODULES:
        for imp in imports_of(module):
            if not imp.module.startswith("parapose") or imp.module == EXTENSION:
                continue
            name = f"{imp.module}.{imp.name}" if imp.name else None
            if imp.module not in MODULES:
                missing.append(f"{MODULES[module].relative_to(ROOT)}:{imp.line}: no module {imp.module}")
            elif (
                imp.module == "parapose"
                and name not in MODULES
                and name != EXTENSION
                and imp.name not in public
            ):
                missing.append(f"{MODULES[module].relative_to(ROOT)}:{imp.line}: parapose has no {imp.name}")
    assert not missing, "\n".join(missing)


def test_no_import_cycles() -> None:
    cycles = find_cycles()
    assert not cycles, "import cycles (function-level imports count):\n" + "\n".join(
        " ↔ ".join(c) for c in cycles
    )


ALLOWED_PRIVATE_MODULES = {"parapose._core", "parapose._arrays"}


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_imports() -> list[str]:
    """``path:line: module.name`` of every private name imported from another ``parapose`` module."""
    found = []
    for module in MODULES:
        for imp in imports_of(module):
            if not imp.module.startswith("parapose"):
                continue
            taken = f"{imp.module}.{imp.name}" if imp.name else imp.module
            segments = taken.split(".")[1:]
            if taken in ALLOWED_PRIVATE_MODULES:
                continue
            if imp.module in ALLOWED_PRIVATE_MODULES:
                segments = segments[-1:]
            if any(is_private(s) for s in segments):
                found.append(f"{MODULES[module].relative_to(ROOT)}:{imp.line}: {taken}")
    return found


def test_no_private_name_is_imported_from_another_module() -> None:
    found = private_imports()
    assert not found, "private names imported across modules:\n" + "\n".join(found)


def test_no_file_is_over_the_line_limit_unless_allowed() -> None:
    too_long = {}
    for path in sorted(CHECKED_FOR_LENGTH):
        key = path.relative_to(ROOT).as_posix()
        lines = len(path.read_text(encoding="utf-8").splitlines())
        if lines > MAX_LINES and key not in LONG_FILES_ALLOWED:
            too_long[key] = lines
    assert not too_long, f"files over {MAX_LINES} lines: {too_long}"


def test_the_allow_list_names_only_long_files() -> None:
    for key, reason in LONG_FILES_ALLOWED.items():
        path = ROOT / key
        assert path.is_file(), key
        assert reason.strip(), key
        assert len(path.read_text(encoding="utf-8").splitlines()) > MAX_LINES, key


CODE_BLOCK = re.compile(r"```(?:python|py|pycon)?\n(.*?)```", re.DOTALL)
ATTRIBUTE = re.compile(r"\bparapose((?:\.[A-Za-z_]\w*)+)")
FROM_IMPORT = re.compile(r"^\s*(?:>>>\s*)?from (parapose(?:\.\w+)*) import \(?([\w, \n]+)\)?", re.M)


def documented_names() -> list[tuple[str, str, tuple[str, ...]]]:
    """(document, module, attribute path) for every ``parapose`` name the docs' code blocks use."""
    found = []
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for block in CODE_BLOCK.findall(doc.read_text(encoding="utf-8")):
            for match in FROM_IMPORT.finditer(block):
                for name in match.group(2).replace("\n", " ").split(","):
                    if name.strip():
                        found.append((doc.name, match.group(1), (name.strip().split()[0],)))
            for match in ATTRIBUTE.finditer(block):
                found.append((doc.name, "parapose", tuple(match.group(1).split(".")[1:])))
    return sorted(set(found))


def test_the_docs_show_parapose_names() -> None:
    assert any(module == "parapose" for _, module, _ in documented_names())


@pytest.mark.parametrize(("doc", "module", "path"), documented_names())
def test_every_documented_name_resolves(doc: str, module: str, path: tuple[str, ...]) -> None:
    value = importlib.import_module(module)
    walked = module
    for attribute in path:
        walked = f"{walked}.{attribute}"
        if not hasattr(value, attribute) and f"{walked}".startswith("parapose"):
            try:
                value = importlib.import_module(walked)
                continue
            except ModuleNotFoundError:
                pass
        assert hasattr(value, attribute), f"{doc}: {walked} does not resolve"
        value = getattr(value, attribute)


def test_architecture_md_names_existing_paths_and_every_package() -> None:
    """Every backticked path in ARCHITECTURE.md outside its diagrams exists: one with a ``/`` from
    the repository's root (``*`` globs allowed, a trailing ``/`` a folder), a bare source file name
    (``tick.rs``) somewhere in the tree; and every Python subpackage and Rust source folder has a
    row (named from the root with its trailing ``/``)."""
    text = (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.DOTALL)
    tokens = {t for t in re.findall(r"`([^`\s]+)`", text) if re.fullmatch(r"[\w.*-][\w.*/-]*", t)}
    paths = sorted(t for t in tokens if "/" in t)
    source_file = re.compile(r"[\w.*-]+\.(py|pyi|rs|md|toml|csv)")
    bare_files = sorted(t for t in tokens if "/" not in t and source_file.fullmatch(t))
    file_names: set[str] = set()
    for _, folders, files in os.walk(ROOT):
        folders[:] = [d for d in folders if d not in {".git", ".venv", "target", "dist", "__pycache__"}]
        file_names.update(files)

    def exists(path: str) -> bool:
        return any(p.is_dir() or not path.endswith("/") for p in ROOT.glob(path.rstrip("/")))

    assert len(paths) > 40, "ARCHITECTURE.md names its folders and files from the repository's root"
    missing = [p for p in paths if not exists(p)]
    missing += [f for f in bare_files if not fnmatch.filter(file_names, f)]
    assert not missing, f"ARCHITECTURE.md names paths that do not exist: {missing}"
    packages = [p for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()]
    rust_folders = [p for p in ROOT.glob("crates/*/src/*") if p.is_dir()]
    unnamed = [f"{p.relative_to(ROOT)}/" for p in sorted(packages + rust_folders)]
    unnamed = [p for p in unnamed if p not in tokens]
    assert not unnamed, f"ARCHITECTURE.md has no row for: {unnamed}"
