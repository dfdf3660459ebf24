"""Issue 22's structure rules, checked by scripts/fn_lengths.py: no front-end function
(crates/tsd-cli/src, crates/tsd-py/src) longer than 100 lines, and no two files of a crate that
import each other."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("fn_lengths", ROOT / "scripts" / "fn_lengths.py")
assert _spec is not None and _spec.loader is not None
fn_lengths = importlib.util.module_from_spec(_spec)
sys.modules["fn_lengths"] = fn_lengths
_spec.loader.exec_module(fn_lengths)

MAX_LINES = 100


def test_no_front_end_function_is_longer_than_100_lines() -> None:
    folders = [ROOT / "crates" / "tsd-cli" / "src", ROOT / "crates" / "tsd-py" / "src"]
    long = fn_lengths.long_functions(folders, MAX_LINES)
    assert not long, "functions over 100 lines: " + ", ".join(
        f"{f.path.relative_to(ROOT)}:{f.line} {f.name} ({f.lines})" for f in long
    )


def test_no_two_files_of_a_crate_import_each_other() -> None:
    pairs = fn_lengths.import_cycles(sorted((ROOT / "crates").glob("*/src")))
    assert not pairs, "files importing each other: " + ", ".join(
        f"{a.relative_to(ROOT)} <-> {b.relative_to(ROOT)}" for a, b in pairs
    )


def test_lengths_skip_braces_in_strings_chars_and_comments(tmp_path: Path) -> None:
    f = tmp_path / "a.rs"
    f.write_text(
        "fn short<'a>(x: &'a str) -> char {\n"
        '    let s = "}}}"; let r = r#"}"#; // }\n'
        "    /* } /* } */ } */\n"
        "    '}'\n"
        "}\n"
        "trait T { fn declared(&self); }\n"
        "fn long() {\n" + "    let _ = 1;\n" * 101 + "}\n",
        encoding="utf-8",
    )
    found = {fn.name: fn.lines for fn in fn_lengths.functions(f)}
    assert found == {"short": 5, "long": 103}, found
    assert [fn.name for fn in fn_lengths.long_functions([tmp_path], MAX_LINES)] == ["long"]


def test_cycles_are_found_through_use_super_inline_paths_and_root_reexports(
    tmp_path: Path,
) -> None:
    src = tmp_path / "src"
    (src / "d").mkdir(parents=True)
    (src / "lib.rs").write_text("mod a; mod b; mod c; mod d;\npub use c::Thing;\n")
    (src / "a.rs").write_text("use crate::{b::X, Thing};\n")
    (src / "b.rs").write_text("pub struct X;\nfn f() { crate::a::g(); }\n")
    (src / "c.rs").write_text("pub struct Thing;\nfn f() { let _ = crate::a::Y; }\n")
    (src / "d.rs").write_text("mod e;\n#[cfg(test)]\nmod tests { use super::*; }\n")
    (src / "d" / "e.rs").write_text("use super::super::b::X;\n")
    pairs = {(a.name, b.name) for a, b in fn_lengths.import_cycles([src])}
    assert pairs == {("a.rs", "b.rs"), ("a.rs", "c.rs")}, pairs
