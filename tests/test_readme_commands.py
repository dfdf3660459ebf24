"""Every shell command of README.md, docs/deploy.md and models/README.md runs as written.

Each ``sh`` block is one test: its commands run in order, in a fresh folder that holds what a
checkout holds (``maps/``, a copy of ``models/``, ``docs/img/``), through the release binary
that ``cargo test --release`` builds. Long commands run with a smaller budget (fewer trials,
steps or repetitions; ``shrink``), which is the only change made to them. A command this file
does not know how to run fails the test, so a new command in the docs cannot go untested;
the few that are not run here say why in ``NOT_RUN``.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
CLI = REPO / "target" / "release" / "tsd"
DOCS = [REPO / "README.md", REPO / "docs" / "deploy.md", REPO / "models" / "README.md"]

#: Commands that are not run here, by their first words, and why.
NOT_RUN = {
    ("bash", ".ci/run"): "it is the test command itself (this file runs inside it)",
    ("cargo", "install"): "installs into ~/.cargo; the installed binary is tested in "
    "crates/tsd-cli/tests (a copy of the binary away from the checkout)",
    ("python", "-m", "venv"): ".ci/run makes the test virtualenv exactly so",
    (".", ".venv/bin/activate"): "activates the virtualenv; .ci/run makes and activates its own",
    ("pip", "install"): ".ci/run installs the wheel exactly so",
    ("maturin", "build"): ".ci/run builds the wheel exactly so",
}

#: Repository scripts the docs' blocks run (short: they run as written, with the installed
#: wheel).
SCRIPTS = {"scripts/clutter_split.py"}

#: Commands the docs show failing, and what their error must say.
FAILS = {
    "tsd eval --map maps/buildings/door_turn.yaml --paper": "no path for the box",
}

#: Run folders some blocks read, and the README command that makes each (shrunk as well).
MADE_BY = {
    "runs/sle6/": ["train", "--sle-size", "6", "--preset", "fast", "--out", "runs/sle6"],
}

#: Budget flags set on long commands: (sub-command words, flag, value).
SHRINK = [
    (("eval",), "--trials", "2"),
    (("reproduce",), "--trials", "1"),
    (("train",), "--total-timesteps", "300"),
    (("train",), "--max-episodes", "2"),
    (("bench", "sim"), "--single-steps", "500"),
    (("bench", "sim"), "--batch-steps", "2000"),
    (("bench", "sim"), "--rounds", "1"),
    (("bench", "sim"), "--resets", "10"),
    (("bench", "dqn"), "--iters", "2"),
    (("bench", "soak"), "--steps", "2000"),
    (("bench", "decomp"), "--reps", "1"),
]


def shell_blocks() -> list[tuple[str, int, str]]:
    """``(file, index, text)`` of every ``sh`` block."""
    out = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        for i, block in enumerate(re.findall(r"```sh\n(.*?)```", text, flags=re.S)):
            out.append((str(doc.relative_to(REPO)), i, block))
    return out


def commands(block: str) -> list[list[str]]:
    """The block's commands as argument lists: continuation lines joined, comments dropped,
    ``a; b`` and ``a && b`` split."""
    text = block.replace("\\\n", " ")
    cmds = []
    for line in text.splitlines():
        words = shlex.split(line, comments=True)
        cmd: list[str] = []
        for w in words + [";"]:
            if w in (";", "&&"):
                if cmd:
                    cmds.append(cmd)
                cmd = []
            else:
                cmd.append(w.rstrip(";"))
                if w.endswith(";") and w != ";":
                    cmds.append(cmd)
                    cmd = []
    return cmds


def not_run(cmd: list[str]) -> str | None:
    for prefix, why in NOT_RUN.items():
        if tuple(cmd[: len(prefix)]) == prefix:
            return why
    return None


def tsd_args(cmd: list[str]) -> list[str]:
    """The arguments of ``tsd``: ``tsd ARGS`` or ``cargo run --release -p tsd-cli -- ARGS``."""
    if cmd[0] == "tsd":
        return cmd[1:]
    if cmd[:5] == ["cargo", "run", "--release", "-p", "tsd-cli"] and cmd[5] == "--":
        return cmd[6:]
    raise AssertionError(f"the docs have a command this test cannot run: {shlex.join(cmd)}")


def shrink(args: list[str]) -> list[str]:
    """``args`` with the smaller budgets of ``SHRINK`` (an existing value is replaced)."""
    args = list(args)
    for words, flag, value in SHRINK:
        if tuple(args[: len(words)]) != words:
            continue
        if flag == "--total-timesteps" and "--resume" in args:
            value = "600"  # a resumed run's budget counts the steps it already made
        eq = [i for i, a in enumerate(args) if a.startswith(flag + "=")]
        if flag in args:
            args[args.index(flag) + 1] = value
        elif eq:
            args[eq[0]] = f"{flag}={value}"
        else:
            args += [flag, value]
    return args


def checkout_like(tmp: Path) -> Path:
    """A folder with what the commands read: maps (linked), models (copied, since some commands
    write into models/), docs/img."""
    (tmp / "maps").symlink_to(REPO / "maps")
    shutil.copytree(
        REPO / "models", tmp / "models", ignore=shutil.ignore_patterns("*-run", "*-soup")
    )
    (tmp / "docs" / "img").mkdir(parents=True)
    return tmp


BLOCKS = shell_blocks()


def test_the_docs_have_shell_commands() -> None:
    assert len(BLOCKS) >= 8, "README.md, docs/deploy.md and models/README.md lost their commands"


@pytest.mark.parametrize(("doc", "index", "block"), BLOCKS, ids=[f"{d}#{i}" for d, i, _ in BLOCKS])
def test_shell_block_runs(doc: str, index: int, block: str, tmp_path: Path) -> None:
    assert CLI.is_file(), f"{CLI} is not built: cargo build --release -p tsd-cli"
    cwd = checkout_like(tmp_path)
    ran = 0
    for folder, maker in MADE_BY.items():
        if folder in block and shlex.join(maker) not in " ".join(block.split()):
            subprocess.run(
                [str(CLI), *shrink(maker), "--quiet"],
                cwd=cwd,
                check=True,
                capture_output=True,
                timeout=600,
            )
    for cmd in commands(block):
        if not_run(cmd):
            continue
        if cmd[0] == "python" and cmd[1] in SCRIPTS:
            # A repository script, run as written with this interpreter (the installed wheel).
            done = subprocess.run(
                [sys.executable, str(REPO / cmd[1]), *cmd[2:]],
                cwd=cwd,
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert done.returncode == 0, (
                f"{doc}, block {index}: `{shlex.join(cmd)}` failed with {done.returncode}:\n"
                f"{done.stderr[-2000:]}"
            )
            ran += 1
            continue
        args = shrink(tsd_args(cmd))
        done = subprocess.run(
            [str(CLI), *args], cwd=cwd, capture_output=True, text=True, timeout=600
        )
        expected = FAILS.get(shlex.join(cmd))
        if expected is not None:
            assert done.returncode != 0 and expected in done.stderr, (
                f"{doc}, block {index}: `{shlex.join(cmd)}` should fail with {expected!r}:\n"
                f"{done.stderr[-2000:]}"
            )
            ran += 1
            continue
        assert done.returncode == 0, (
            f"{doc}, block {index}: `{shlex.join(cmd)}` (run as `tsd {shlex.join(args)}`) "
            f"failed with {done.returncode}:\n{done.stderr[-2000:]}"
        )
        ran += 1
    if ran == 0:
        reasons = {not_run(c) for c in commands(block)}
        assert reasons and None not in reasons, f"{doc}, block {index} ran nothing"


def test_commands_are_split_as_a_shell_would() -> None:
    cmds = commands("tsd a --x 1; tsd b   # note\ntsd c \\\n  --y 2 && tsd d\n")
    assert cmds == [["tsd", "a", "--x", "1"], ["tsd", "b"], ["tsd", "c", "--y", "2"], ["tsd", "d"]]
    assert shrink(["eval", "--map", "maze", "--trials", "100"]) == [
        "eval",
        "--map",
        "maze",
        "--trials",
        "2",
    ]
    assert shrink(["bench", "soak", "--steps=100000"]) == ["bench", "soak", "--steps=2000"]
