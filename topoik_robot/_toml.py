"""TOML input files (scenarios, editor scripts, servo maps): reading and one error style.

Every defect in a TOML file raises the caller's :class:`~topoik_robot.errors.TopoIKError`
subclass as ``<file>:<line>: key '<key>': <problem>``: the key is dotted from its table
(``solver.k``, ``drag.keys``, ``move[0].frames``, ``robot.protocol``), and the line is
found in the text (left out when the data did not come from a file); the line locates
the table of an array (the second ``[[drag]]``).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Generic, TypeVar

from ._validate import read_text
from .errors import TopoIKError


def read_toml(path: Path, error: type[TopoIKError], noun: str,
              hint: str = "") -> tuple[dict[str, Any], str]:
    """The parsed document and the text of a TOML file; ``error`` naming the file when it is
    missing, unreadable, not UTF-8 text (``hint`` added) or not valid TOML."""
    text = read_text(path, error, noun, hint)
    return parse_toml(text, path, error), text


def parse_toml(text: str, where: str | Path, error: type[TopoIKError]) -> dict[str, Any]:
    """``tomllib.loads`` with its error as ``error`` naming ``where``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where}: invalid TOML: {exc}") from None


def line_of(text: str, key: str, section: str | None = None, index: int = 0) -> int | None:
    """Line (1-based) where ``key`` is set: in the ``index``-th ``[section]`` / ``[[section]]``
    block when ``section`` is given (or an inline ``section = { key = ... }``), else at the
    top level; falls back to the first line setting ``key`` anywhere, then to the block's
    header. ``key = ""`` asks for the block itself."""
    header = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*$")
    keypat = re.compile(rf"(^|[\s{{,.]){re.escape(key)}\s*=") if key else None
    inline = re.compile(rf"^\s*{re.escape(section)}\s*=") if section else None
    current, count = "", dict[str, int]()
    first_any = block = None
    for no, raw in enumerate(text.splitlines(), start=1):
        code = raw.split("#", 1)[0]
        m = header.match(code)
        if m:
            current = m.group(1).strip()
            count[current] = count.get(current, -1) + 1
            if section is None and key and current.split(".")[-1] == key:
                return no
            if section is not None and current == section and count[current] == index:
                block = no
            continue
        in_block = (section is None and current == "") or (
            section is not None and current == section and count[current] == index)
        is_inline = inline is not None and current == "" and bool(inline.search(code))
        if keypat is None:
            if is_inline:
                return no
            continue
        if keypat.search(code):
            if in_block or is_inline:
                return no
            first_any = first_any or no
    return first_any or block


E = TypeVar("E", bound=TopoIKError)


class TomlChecker(Generic[E]):
    """Builds errors that name the file, the key and its line, and checks common types.

    ``section`` and ``index`` locate a key in the ``index``-th ``[section]`` or
    ``[[section]]`` table (for the line number only; the key itself is given dotted).
    ``context`` starts every problem (a servo's "id 5 (r_el)"); see :meth:`within`.
    """

    def __init__(self, text: str, path: Path | str, error: type[E], context: str = "") -> None:
        self.text = text
        self.path = path
        self.error = error
        self.context = context

    def within(self, context: str) -> TomlChecker[E]:
        """The same checker, its problems starting with ``context``."""
        return TomlChecker(self.text, self.path, self.error, context)

    def fail(self, key: str, problem: str, section: str | None = None,
             index: int = 0) -> E:
        """The error for ``key`` (raise it)."""
        search = key.split(".")[-1].split("[")[0]
        line = line_of(self.text, search, section, index) if self.text else None
        if line is None and section is not None and self.text:
            line = line_of(self.text, "", section, index)
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        context = f"{self.context}: " if self.context else ""
        return self.error(f"{where}: key {key!r}: {context}{problem}")

    def number(self, value: Any, key: str, *, lo: float | None = None, hi: float | None = None,
               integer: bool = False, section: str | None = None, index: int = 0,
               strict_lo: bool = False) -> float:
        """``value`` if it is a finite number (an integer with ``integer``) in range."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {value!r}", section, index)
        if integer and (not isinstance(value, int)):
            raise self.fail(key, f"must be an integer, got {value!r}", section, index)
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value!r}", section, index)
        if lo is not None and (value <= lo if strict_lo else value < lo):
            rel = ">" if strict_lo else ">="
            raise self.fail(key, f"must be {rel} {lo}, got {value!r}", section, index)
        if hi is not None and value > hi:
            raise self.fail(key, f"must be <= {hi}, got {value!r}", section, index)
        return value

    def table(self, value: Any, key: str, section: str | None = None,
              index: int = 0) -> Mapping[str, Any]:
        """``value`` if it is a table."""
        if not isinstance(value, Mapping):
            raise self.fail(key, "must be a table", section, index)
        return value

    def known_keys(self, table: Mapping[str, Any], known: Iterable[str], prefix: str = "",
                   section: str | None = None, index: int = 0) -> None:
        """Fail on the first key of ``table`` that is not ``known`` (``prefix`` dots it)."""
        known = set(known)
        for key in table:
            if key not in known:
                raise self.fail(f"{prefix}{key}", "unknown key; known keys: "
                                f"{', '.join(sorted(known))}", section, index)
