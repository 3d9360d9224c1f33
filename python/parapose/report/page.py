"""One report page: sections of text, facts, tables, inline figures, preformatted text and links,
written as a single self-contained HTML file (the template in :mod:`.template`)."""

from __future__ import annotations

import base64
import io
import os
import shlex
import struct
import sys
import urllib.parse
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import jinja2

from ..errors import InvalidInputError
from .template import PAGE_TEMPLATE

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MplFigure

__all__ = ["Figure", "ReportPage", "Section", "Table"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_FIGURE_DPI = 100
_ENVIRONMENT = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=True)
_TEMPLATE = _ENVIRONMENT.from_string(PAGE_TEMPLATE)


def _cell(value: Any) -> str:
    """A table cell: floats to 4 significant digits, None as ``-``."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value + 0.0:.4g}"
    return str(value)


@dataclass(frozen=True)
class Table:
    """A table: ``header`` (n cells) and ``rows`` (each n cells); the last ``reference_rows`` rows are
    published figures (the thesis's), shown apart. Cells are str, numbers or None (``-``)."""

    header: Sequence[Any]
    rows: Sequence[Sequence[Any]]
    title: str = ""
    reference_rows: int = 0
    kind: Literal["table"] = field(default="table", init=False)

    def __post_init__(self) -> None:
        width = len(self.header)
        for number, row in enumerate(self.rows, 1):
            if len(row) != width:
                raise InvalidInputError(
                    f"table {self.title!r}: row {number} has {len(row)} cells, the header {width}"
                )
        object.__setattr__(self, "header", [_cell(cell) for cell in self.header])
        object.__setattr__(self, "rows", [[_cell(cell) for cell in row] for row in self.rows])


@dataclass(frozen=True)
class Figure:
    """A PNG figure inline (base64), with its pixel size and caption."""

    png_base64: str
    width_px: int
    height_px: int
    caption: str
    kind: Literal["figure"] = field(default="figure", init=False)

    @classmethod
    def from_png(cls, png: bytes, caption: str, source: str = "figure") -> Figure:
        """From PNG bytes; anything else is an ``InvalidInputError`` naming ``source``."""
        if len(png) < 24 or not png.startswith(_PNG_SIGNATURE) or png[12:16] != b"IHDR":
            raise InvalidInputError(f"{source} is not a PNG image (the report inlines PNG figures only)")
        width, height = struct.unpack(">II", png[16:24])
        return cls(base64.b64encode(png).decode("ascii"), width, height, caption)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], caption: str) -> Figure:
        """From a PNG file (one a command wrote beside the report)."""
        return cls.from_png(Path(path).read_bytes(), caption, os.fspath(path))

    @classmethod
    def from_matplotlib(cls, figure: MplFigure, caption: str) -> Figure:
        """From a matplotlib figure, rendered as PNG at 100 dpi."""
        buffer = io.BytesIO()
        figure.savefig(buffer, dpi=_FIGURE_DPI, format="png")
        return cls.from_png(buffer.getvalue(), caption)


@dataclass(frozen=True)
class _Text:
    text: str
    kind: Literal["text"] = field(default="text", init=False)


@dataclass(frozen=True)
class _Facts:
    rows: list[tuple[str, str]]
    kind: Literal["facts"] = field(default="facts", init=False)


@dataclass(frozen=True)
class _Code:
    text: str
    title: str
    kind: Literal["code"] = field(default="code", init=False)


@dataclass(frozen=True)
class _Links:
    links: list[tuple[str, str, str]]
    kind: Literal["links"] = field(default="links", init=False)


@dataclass
class Section:
    """A heading and its blocks, in order; each adder returns the section (calls chain)."""

    heading: str
    blocks: list[Any] = field(default_factory=list)

    def text(self, text: str) -> Section:
        """A paragraph."""
        self.blocks.append(_Text(text))
        return self

    def facts(self, rows: Iterable[tuple[str, Any]]) -> Section:
        """A two-column table of names and values."""
        self.blocks.append(_Facts([(name, _cell(value)) for name, value in rows]))
        return self

    def table(self, table: Table) -> Section:
        """A table (:class:`Table`)."""
        self.blocks.append(table)
        return self

    def figure(self, figure: Figure) -> Section:
        """An inline figure (:class:`Figure`)."""
        self.blocks.append(figure)
        return self

    def code(self, text: str, title: str = "") -> Section:
        """Preformatted text: a settings file, a terminal table."""
        self.blocks.append(_Code(text, title))
        return self

    def links(self, links: Iterable[tuple[str, str, str]]) -> Section:
        """Links ``(href, label, note)``; an href is a relative path (made URL-safe here)."""
        self.blocks.append(_Links([(urllib.parse.quote(href), label, note) for href, label, note in links]))
        return self


def _version() -> str:
    try:
        return metadata.version("parapose")
    except metadata.PackageNotFoundError:
        return "(not installed)"


@dataclass
class ReportPage:
    """A report page: ``title``, an optional ``subtitle``, a ``status`` line (green when
    ``status_ok``, red otherwise) and sections. :meth:`write` renders it."""

    title: str
    subtitle: str = ""
    status: str = ""
    status_ok: bool = True
    sections: list[Section] = field(default_factory=list)

    def section(self, heading: str) -> Section:
        """Append a section and return it."""
        section = Section(heading)
        self.sections.append(section)
        return section

    def render(self, command: Sequence[str] | None = None) -> str:
        """The page as HTML; ``command`` (default ``sys.argv`` when run as ``parapose``) is shown as
        the command that produced it."""
        argv = list(sys.argv) if command is None else list(command)
        if command is None and (not argv or Path(argv[0]).name != "parapose"):
            argv = []
        written = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
        return _TEMPLATE.render(
            page=self, version=_version(), written=written, command=shlex.join(argv) if argv else ""
        )

    def write(self, path: str | os.PathLike[str], command: Sequence[str] | None = None) -> Path:
        """Write the page to ``path`` (UTF-8) and return the path. Raises ``OSError`` when it cannot."""
        out = Path(path)
        out.write_text(self.render(command), encoding="utf-8")
        return out
