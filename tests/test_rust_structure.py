"""The Rust crates' structure: no import cycle between sibling modules, no oversized source file.

Parses the sources as text (no Rust toolchain needed). A module `a` *uses* a module `b` when code
in `a` (or in a module inside `a`) names an item of `b` or of a module inside `b`: through
`crate::…`, `super::…`, `self::…`, or a name a `use` brought in. A path that ends at an item a
module re-exports (`pub use x::Item`) counts as a use of the module that defines the item. Each use
is lifted to the two sibling modules under the lowest common ancestor of user and used (a use of
`crate::kinematics::ik` from `crate::model` is the edge `model -> kinematics` among the crate root's
children); uses between a module and its own ancestors are not sibling edges. Code behind
`#[cfg(test)]` (unit-test modules) is not part of the library's structure and is left out. Comments
and string literals are blanked first, so a doc link is not a use.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CRATES = ROOT / "crates"

MAX_LINES = 600

# Files over MAX_LINES that are one concept, with the reason each is not split.
LONG_FILES_ALLOWED: dict[str, str] = {
    "crates/parapose-core/tests/kinematics_properties.rs": (
        "one concept: the property tests of the kinematics (IK, FK, Jacobians, batch paths, thesis "
        "trajectories) over one sampling of the thesis workspace, whose strategies, tolerances and "
        "helpers every section shares"
    ),
}

_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_PATH_PREFIX = re.compile(rf"\b(?:crate|super|self)(?:\s*::\s*{_IDENT})+")
_USE = re.compile(r"\buse\s+([^;]+);")
_PUB_USE = re.compile(r"\bpub(?:\s*\([^)]*\))?\s+use\s+([^;]+);")
_INLINE_MOD = re.compile(rf"\bmod\s+({_IDENT})\s*\{{")
_FILE_MOD = re.compile(rf"\bmod\s+({_IDENT})\s*;")
_TEST_ONLY = re.compile(r"#\[cfg\(test\)\]\s*(?:#\[[^\]]*\]\s*)*(?:pub(?:\([^)]*\))?\s+)?$")


def _is_test_only(text: str, mod_start: int) -> bool:
    """Whether the `mod` at `mod_start` is behind `#[cfg(test)]`."""
    return _TEST_ONLY.search(text[max(0, mod_start - 300) : mod_start]) is not None


_LEXEME = re.compile(
    r"//[^\n]*"  # line comment
    r"|/\*"  # block comment (nested ones are matched by hand)
    r'|b?r(#*)".*?"\1'  # raw string
    r'|b?"(?:\\.|[^"\\])*"'  # string
    r"|b?'(?:\\[^']{1,10}|[^'\\\n])'",  # char (a lifetime has no closing quote)
    re.DOTALL,
)


def blank_comments_and_strings(source: str) -> str:
    """The source with comments, string and char literals replaced by spaces (newlines kept)."""
    out: list[str] = []
    pos = 0
    while (m := _LEXEME.search(source, pos)) is not None:
        start, end = m.start(), m.end()
        if m.group(0) == "/*":
            depth = 1
            while depth and end < len(source):
                nxt = re.compile(r"/\*|\*/").search(source, end)
                if nxt is None:
                    end = len(source)
                    break
                depth += 1 if nxt.group(0) == "/*" else -1
                end = nxt.end()
        out.append(source[pos:start])
        out.append(re.sub(r"[^\n]", " ", source[start:end]))
        pos = end
    out.append(source[pos:])
    return "".join(out)


def expand_use_tree(tree: str) -> list[tuple[list[str], str | None]]:
    """The paths of a `use` tree, each with the name it binds (`None` for a glob).

    `a::{b, c::{self, d as e}, f::*}` → `[a,b]`→b, `[a,c]`→c, `[a,c,d]`→e, `[a,f]`→None.
    """
    tree = re.sub(r"\s+", "", re.sub(r"\s+as\s+", "@", tree))
    results: list[tuple[list[str], str | None]] = []

    def split_top(body: str) -> list[str]:
        parts, depth, start = [], 0, 0
        for k, ch in enumerate(body):
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            elif ch == "," and depth == 0:
                parts.append(body[start:k])
                start = k + 1
        parts.append(body[start:])
        return [p for p in parts if p]

    def walk(prefix: list[str], part: str) -> None:
        brace = part.find("{")
        if brace >= 0:
            head = [s for s in part[:brace].split("::") if s]
            for sub in split_top(part[brace + 1 : part.rindex("}")]):
                walk(prefix + head, sub)
            return
        part, _, alias = part.partition("@")
        segments = [s for s in part.split("::") if s]
        if segments and segments[-1] == "*":
            results.append((prefix + segments[:-1], None))
            return
        path = prefix + segments[:-1] if segments and segments[-1] == "self" else prefix + segments
        if path:
            results.append((path, alias if alias and alias != "_" else path[-1]))

    walk([], re.sub(r"^::", "", tree))
    return results


@dataclass
class Module:
    """One module: its absolute path below the crate root and the code that belongs to it."""

    path: tuple[str, ...]
    file: Path
    # (line, code) chunks: the file's code outside inline modules, or an inline module's body.
    code: list[tuple[int, str]] = field(default_factory=list)
    reexports: dict[str, list[str]] = field(default_factory=dict)
    aliases: dict[str, list[str]] = field(default_factory=dict)


def _split_inline_modules(text: str) -> list[tuple[tuple[str, ...], int, str]]:
    """The text cut into (relative module path, first line, code) pieces at inline `mod x { }`."""
    pieces: list[tuple[tuple[str, ...], int, str]] = []

    def cut(rel: tuple[str, ...], body: str, first_line: int) -> None:
        outside: list[str] = []
        pos = 0
        for m in _INLINE_MOD.finditer(body):
            if m.start() < pos:
                continue
            depth, j = 1, m.end()
            while j < len(body) and depth:
                depth += {"{": 1, "}": -1}.get(body[j], 0)
                j += 1
            outside.append(body[pos : m.start()])
            outside.append("\n" * body[m.start() : j].count("\n"))
            if not _is_test_only(body, m.start()):
                inner_line = first_line + body[: m.end()].count("\n")
                cut((*rel, m.group(1)), body[m.end() : j - 1], inner_line)
            pos = j
        outside.append(body[pos:])
        pieces.append((rel, first_line, "".join(outside)))

    cut((), text, 1)
    return pieces


def load_crate(src: Path) -> dict[tuple[str, ...], Module]:
    """Every module of the crate whose root is `src/lib.rs`, found by following `mod x;`."""
    modules: dict[tuple[str, ...], Module] = {}

    def load(path: tuple[str, ...], file: Path) -> None:
        text = blank_comments_and_strings(file.read_text())
        for rel, line, code in _split_inline_modules(text):
            mod = modules.setdefault(path + rel, Module(path + rel, file))
            mod.code.append((line, code))
        # Child files: `a/b.rs` or `a/b/mod.rs` next to `a.rs` / `a/mod.rs` / `lib.rs`.
        child_dir = file.parent if file.name in ("lib.rs", "main.rs", "mod.rs") else file.parent / file.stem
        outside_code = "".join(code for rel, _, code in _split_inline_modules(text) if rel == ())
        for m in _FILE_MOD.finditer(outside_code):
            if _is_test_only(outside_code, m.start()):
                continue
            name = m.group(1)
            for candidate in (child_dir / f"{name}.rs", child_dir / name / "mod.rs"):
                if candidate.exists():
                    load((*path, name), candidate)
                    break

    load((), src / "lib.rs")
    return modules


def _absolute(current: tuple[str, ...], segments: list[str], mod: Module | None) -> list[str] | None:
    """`segments` as seen from module `current` made absolute (None: an external crate or std)."""
    if not segments:
        return None
    head = segments[0]
    if head == "crate":
        return segments[1:]
    if head in ("self", "super"):
        base = list(current)
        rest = segments
        while rest and rest[0] in ("self", "super"):
            if rest[0] == "super":
                if not base:
                    return None
                base.pop()
            rest = rest[1:]
        return base + rest
    if mod is not None and head in mod.aliases:
        return mod.aliases[head] + segments[1:]
    return None


class Resolver:
    """Maps a path to the module that defines what it names, following `pub use` re-exports."""

    def __init__(self, modules: dict[tuple[str, ...], Module]):
        self.modules = modules
        for mod in modules.values():
            for _, code in mod.code:
                for tree in _PUB_USE.findall(code):
                    for segments, name in expand_use_tree(tree):
                        target = _absolute(mod.path, segments, mod) or self._child_path(mod, segments)
                        if target is not None and name is not None:
                            mod.reexports[name] = target

    def _child_path(self, mod: Module, segments: list[str]) -> list[str] | None:
        """A 2018-edition path that starts at a child module (`use pid::Pid` in `control`)."""
        if segments and (*mod.path, segments[0]) in self.modules:
            return list(mod.path) + segments
        return None

    def defining_module(self, path: list[str], depth: int = 0) -> tuple[str, ...]:
        k = len(path)
        while k > 0 and tuple(path[:k]) not in self.modules:
            k -= 1
        module = tuple(path[:k])
        rest = path[k:]
        if rest and depth < 16:
            target = self.modules[module].reexports.get(rest[0])
            if target is not None and target != path[: k + 1]:
                return self.defining_module(target + rest[1:], depth + 1)
        return module


def sibling_edges(src: Path) -> dict[tuple[tuple[str, ...], tuple[str, ...]], str]:
    """Edges `(a, b)` between sibling modules, each with one place in the code that makes it."""
    modules = load_crate(src)
    for mod in modules.values():
        for _, code in mod.code:
            for tree in _USE.findall(code):
                for segments, name in expand_use_tree(tree):
                    target = _absolute(mod.path, segments, None)
                    if target is None and segments and (*mod.path, segments[0]) in modules:
                        target = list(mod.path) + segments
                    if target is not None and name is not None and tuple(target) in modules:
                        mod.aliases[name] = target
    resolver = Resolver(modules)
    alias_pattern = {
        path: re.compile(rf"(?<![A-Za-z0-9_:])({'|'.join(map(re.escape, mod.aliases))})(?:\s*::\s*{_IDENT})*")
        if mod.aliases
        else None
        for path, mod in modules.items()
    }
    edges: dict[tuple[tuple[str, ...], tuple[str, ...]], str] = {}
    for mod in modules.values():
        for first_line, code in mod.code:
            found: list[tuple[int, list[str]]] = []
            for m in _PATH_PREFIX.finditer(code):
                segments = re.sub(r"\s+", "", m.group(0)).split("::")
                found.append((m.start(), segments))
            for tree_match in _USE.finditer(code):
                for segments, _ in expand_use_tree(tree_match.group(1)):
                    found.append((tree_match.start(), segments))
            if (pattern := alias_pattern[mod.path]) is not None:
                for m in pattern.finditer(code):
                    found.append((m.start(), re.sub(r"\s+", "", m.group(0)).split("::")))
            for offset, segments in found:
                target = _absolute(mod.path, segments, mod)
                if target is None:
                    continue
                used = resolver.defining_module(target)
                user = mod.path
                common = 0
                while common < min(len(user), len(used)) and user[common] == used[common]:
                    common += 1
                if common == len(user) or common == len(used):
                    continue  # one is an ancestor of the other
                edge = (user[: common + 1], used[: common + 1])
                line = first_line + code[:offset].count("\n")
                place = f"{_shown(mod.file)}:{line} names {'::'.join(segments)}"
                edges.setdefault(edge, place)
    return edges


def _shown(file: Path) -> str:
    return str(file.relative_to(ROOT)) if file.is_relative_to(ROOT) else str(file)


def find_cycles(edges: dict[tuple[tuple[str, ...], tuple[str, ...]], str]) -> list[list[tuple[str, ...]]]:
    """The strongly connected components with more than one module (Tarjan)."""
    graph: dict[tuple[str, ...], set[tuple[str, ...]]] = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index: dict[tuple[str, ...], int] = {}
    low: dict[tuple[str, ...], int] = {}
    stack: list[tuple[str, ...]] = []
    on_stack: set[tuple[str, ...]] = set()
    components: list[list[tuple[str, ...]]] = []

    def visit(v: tuple[str, ...]) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


CRATE_PARAMS = [
    pytest.param("parapose-core", id="parapose-core"),
    pytest.param("parapose-rt", id="parapose-rt"),
    pytest.param("parapose-py", id="parapose-py"),
]


def test_every_crate_is_checked():
    checked = {param.values[0] for param in CRATE_PARAMS}
    assert checked == {p.name for p in CRATES.iterdir() if (p / "Cargo.toml").exists()}


@pytest.mark.parametrize("crate", CRATE_PARAMS)
def test_sibling_modules_have_no_import_cycle(crate):
    edges = sibling_edges(CRATES / crate / "src")
    cycles = find_cycles(edges)
    report = []
    for component in cycles:
        members = set(component)
        names = ", ".join("::".join(m) for m in component)
        uses = [
            f"    {'::'.join(a)} -> {'::'.join(b)}: {place}"
            for (a, b), place in sorted(edges.items())
            if a in members and b in members
        ]
        report.append(f"cycle among {names}:\n" + "\n".join(uses))
    assert not cycles, "\n".join(report)


@pytest.mark.parametrize("crate", CRATE_PARAMS)
def test_rust_files_are_at_most_600_lines(crate):
    too_long = []
    for file in sorted((CRATES / crate).rglob("*.rs")):
        if "target" in file.relative_to(CRATES / crate).parts:
            continue
        rel = str(file.relative_to(ROOT))
        lines = len(file.read_text().splitlines())
        if lines > MAX_LINES and rel not in LONG_FILES_ALLOWED:
            too_long.append(f"{rel}: {lines} lines")
    assert not too_long, f"over {MAX_LINES} lines (split, or allow with a reason):\n" + "\n".join(too_long)


def test_allowed_long_files_exist_and_are_long():
    for rel, reason in LONG_FILES_ALLOWED.items():
        assert reason.strip(), rel
        assert len((ROOT / rel).read_text().splitlines()) > MAX_LINES, f"{rel} no longer needs the allowance"


def test_the_guard_sees_a_cycle(tmp_path):
    src = tmp_path / "src"
    (src / "a").mkdir(parents=True)
    (src / "lib.rs").write_text("pub mod a;\npub mod b;\n")
    (src / "a" / "mod.rs").write_text("mod inner;\npub use inner::Thing;\n")
    (src / "a" / "inner.rs").write_text("pub struct Thing(crate::b::Other);\n")
    (src / "b.rs").write_text(
        "// crate::nothing is a comment\nuse crate::a::Thing;\npub struct Other;\n"
        "#[cfg(test)]\nmod tests { use crate::a::inner::Thing; }\n"
    )
    cycles = find_cycles(sibling_edges(src))
    assert cycles == [[("a",), ("b",)]]
    (src / "b.rs").write_text(
        'pub struct Other;\nconst S: &str = "crate::a::Thing";\n'
        "#[cfg(test)]\nmod tests {\n    use crate::a::Thing;\n}\n"
    )
    assert find_cycles(sibling_edges(src)) == []
