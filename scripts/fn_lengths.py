#!/usr/bin/env python3
"""Two checks of the Rust sources, without dependencies (issue 22's acceptance):

- `lengths`: the functions longer than N lines (from the line of `fn` to the closing brace,
  both counted) in the given folders;
- `cycles`: files of one crate that import each other (`use crate::x`, `super::x`, `self::x`,
  and inline `crate::x::…` paths; an item re-exported by the crate root counts as an import of
  the file that defines it; the crate root itself, which only declares and re-exports, is left
  out).

    python3 scripts/fn_lengths.py lengths --max 100 crates/tsd-cli/src crates/tsd-py/src
    python3 scripts/fn_lengths.py cycles crates/*/src

Each prints one finding a line and exits with 1 when there is any. Strings, characters,
lifetimes and comments (nested block comments too) are skipped when braces are matched.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path

_CHAR = re.compile(r"'(?:\\u\{[0-9a-fA-F]{1,6}\}|\\x[0-9a-fA-F]{2}|\\.|[^\\'\n])'")
_RAW = re.compile(r'b?r(#*)"')
_FN = re.compile(r"\bfn\s+([A-Za-z_][A-Za-z0-9_]*)")


def blank_code(text: str) -> str:
    """`text` with the contents of comments, strings and character literals replaced by
    spaces (newlines kept), so that braces and words outside them can be found by position."""
    out = list(text)
    i, n = 0, len(text)

    def blank(a: int, b: int) -> None:
        for k in range(a, b):
            if out[k] != "\n":
                out[k] = " "

    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            blank(i, j)
            i = j
        elif text.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif text.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            blank(i, j)
            i = j
        elif (m := _RAW.match(text, i)) and (
            i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")
        ):
            close = '"' + m.group(1)
            j = text.find(close, m.end())
            j = n if j < 0 else j + len(close)
            blank(i, j)
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            blank(i, j + 1)
            i = j + 1
        elif c == "'":
            m = _CHAR.match(text, i)
            if m:
                blank(i, m.end())
                i = m.end()
            else:  # a lifetime or a label
                i += 1
        else:
            i += 1
    return "".join(out)


@dataclass
class Function:
    path: Path
    name: str
    line: int
    lines: int


def _closing_brace(code: str, j: int) -> int:
    """The index of the brace that closes the one at `j` (or `len(code)` if none does), in
    code whose strings and comments `blank_code` has blanked."""
    level, k = 0, j
    while k < len(code):
        if code[k] == "{":
            level += 1
        elif code[k] == "}":
            level -= 1
            if level == 0:
                break
        k += 1
    return k


def functions(path: Path) -> list[Function]:
    """The functions with a body in one file, with their lengths in lines."""
    text = path.read_text(encoding="utf-8")
    code = blank_code(text)
    found = []
    for m in _FN.finditer(code):
        # The body: the first `{` before any `;` (a declaration without a body has none).
        j = m.end()
        depth = 0  # of (), [] and <> around the signature's `;`-free parts
        while j < len(code):
            ch = code[j]
            if ch in "([":
                depth += 1
            elif ch in ")]":
                depth -= 1
            elif ch == ";" and depth <= 0:
                j = -1
                break
            elif ch == "{" and depth <= 0:
                break
            j += 1
        if j < 0 or j >= len(code):
            continue
        k = _closing_brace(code, j)
        first = code.count("\n", 0, m.start()) + 1
        last = code.count("\n", 0, k) + 1
        found.append(Function(path, m.group(1), first, last - first + 1))
    return found


def rust_files(folders: list[Path]) -> list[Path]:
    files: list[Path] = []
    for f in folders:
        files.extend(sorted(f.rglob("*.rs")) if f.is_dir() else [f])
    return files


def long_functions(folders: list[Path], max_lines: int) -> list[Function]:
    """The functions of more than `max_lines` lines in the `.rs` files under `folders`."""
    return [f for p in rust_files(folders) for f in functions(p) if f.lines > max_lines]


# --- import cycles -----------------------------------------------------------------------


def module_of(src: Path, file: Path) -> tuple[str, ...]:
    """The module path of `file` in the crate whose sources are in `src` (() for the root)."""
    rel = file.relative_to(src).with_suffix("")
    parts = rel.parts
    if parts in (("lib",), ("main",)):
        return ()
    if parts[-1] == "mod":
        parts = parts[:-1]
    return tuple(parts)


def _expand_use(tree: str) -> list[list[str]]:
    """The paths of a `use` tree (`a::{b, c::{d, e}}` → a::b, a::c::d, a::c::e)."""
    tree = re.sub(r"\s+", "", tree)
    paths: list[list[str]] = []

    def walk(prefix: list[str], s: str) -> None:
        # Split `s` at top-level commas.
        parts, depth, cur = [], 0, ""
        for ch in s:
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
            else:
                cur += ch
        parts.append(cur)
        for p in parts:
            if not p:
                continue
            if "{" in p:
                head, rest = p.split("{", 1)
                head_parts = [x for x in head.split("::") if x]
                walk(prefix + head_parts, rest[: rest.rfind("}")])
            else:
                p = re.sub(r"\bas\b.*$", "", p)
                paths.append(prefix + [x for x in p.split("::") if x])

    walk([], tree)
    return paths


_USE = re.compile(r"\buse\s+([^;]+);")
_INLINE = re.compile(r"\b(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
_MOD_OPEN = re.compile(r"\bmod\s+([A-Za-z_][A-Za-z0-9_]*)\s*\{")


def _inline_mods_at(code: str) -> list[tuple[int, int, str]]:
    """The inline `mod name { … }` blocks of a file: (start, end, name)."""
    blocks = []
    for m in _MOD_OPEN.finditer(code):
        blocks.append((m.start(), _closing_brace(code, m.end() - 1), m.group(1)))
    return blocks


def references(src: Path, file: Path) -> list[tuple[str, ...]]:
    """The absolute module paths (item names included) that `file` refers to."""
    code = blank_code(file.read_text(encoding="utf-8"))
    here = module_of(src, file)
    mods = _inline_mods_at(code)
    out: list[tuple[str, ...]] = []

    def scope(pos: int) -> tuple[str, ...]:
        inner = [name for (a, b, name) in mods if a < pos < b]
        return here + tuple(inner)

    def absolute(path: list[str], pos: int) -> tuple[str, ...] | None:
        base = list(scope(pos))
        if not path:
            return None
        if path[0] == "crate":
            return tuple(path[1:])
        if path[0] in ("super", "self"):
            while path and path[0] in ("super", "self"):
                if path[0] == "super":
                    if not base:
                        return None
                    base.pop()
                path = path[1:]
            return tuple(base + path)
        return None  # an external crate, std, or a child module named without `self::`

    for m in _USE.finditer(code):
        for p in _expand_use(m.group(1)):
            a = absolute(p, m.start())
            if a is not None:
                out.append(a)
    uses = [(m.start(), m.end()) for m in _USE.finditer(code)]
    for m in _INLINE.finditer(code):
        if any(a <= m.start() < b for a, b in uses):
            continue
        p = [m.group(1)] + [x for x in m.group(2).split("::") if x]
        a = absolute(p, m.start())
        if a is not None:
            out.append(a)
    return out


def _root_reexports(src: Path, modules: dict[tuple[str, ...], Path]) -> dict[str, tuple[str, ...]]:
    """Names the crate root re-exports (`pub use a::{X, Y}`) → the module defining them."""
    table: dict[str, tuple[str, ...]] = {}
    for root in ("lib.rs", "main.rs"):
        f = src / root
        if not f.is_file():
            continue
        code = blank_code(f.read_text(encoding="utf-8"))
        for m in re.finditer(r"\bpub\s+use\s+([^;]+);", code):
            for p in _expand_use(m.group(1)):
                p = [x for x in p if x != "crate"]
                mod = _file_module(tuple(p[:-1]), modules)
                if mod:
                    table[p[-1]] = mod
    return table


def _file_module(path: tuple[str, ...], modules: dict[tuple[str, ...], Path]) -> tuple[str, ...]:
    """The longest prefix of `path` that is a file's module (() if none)."""
    for k in range(len(path), 0, -1):
        if path[:k] in modules:
            return path[:k]
    return ()


def import_cycles(src_dirs: list[Path]) -> list[tuple[Path, Path]]:
    """Pairs of files of one crate that each import the other (each pair once)."""
    cycles = []
    for src in src_dirs:
        files = sorted(src.rglob("*.rs"))
        modules = {module_of(src, f): f for f in files}
        reexports = _root_reexports(src, modules)
        edges: dict[tuple[str, ...], set[tuple[str, ...]]] = {}
        for f in files:
            me = module_of(src, f)
            if me == ():
                continue
            for ref in references(src, f):
                target = _file_module(ref, modules)
                if target == () and len(ref) >= 1 and ref[0] in reexports:
                    target = reexports[ref[0]]
                if target and target != me:
                    edges.setdefault(me, set()).add(target)
        for a, targets in sorted(edges.items()):
            for b in sorted(targets):
                if a < b and a in edges.get(b, set()):
                    cycles.append((modules[a], modules[b]))
    return cycles


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    lp = sub.add_parser("lengths", help="functions longer than --max lines")
    lp.add_argument("--max", type=int, default=100)
    lp.add_argument("folders", nargs="+", type=Path)
    cp = sub.add_parser("cycles", help="files of a crate that import each other")
    cp.add_argument("src_dirs", nargs="+", type=Path)
    args = ap.parse_args(argv)
    if args.what == "lengths":
        found = long_functions(args.folders, args.max)
        for f in sorted(found, key=lambda f: -f.lines):
            print(f"{f.path}:{f.line}: fn {f.name}: {f.lines} lines (max {args.max})")
        return 1 if found else 0
    pairs = import_cycles(args.src_dirs)
    for a, b in pairs:
        print(f"{a} <-> {b}")
    return 1 if pairs else 0


if __name__ == "__main__":
    sys.exit(main())
