#!/usr/bin/env python3
"""Check that the workspace's `rust-version` is at least what the locked dependency graph needs.

Reads `cargo metadata` (the locked graph, all platforms) and takes the largest `rust_version`
that any package reachable from a workspace member through normal (non-dev, non-build)
dependencies declares. Exits 1, naming the packages, when the workspace claims less; prints the
figures either way. Run from the repository: `python3 scripts/check_msrv.py`.
"""

from __future__ import annotations

import json
import subprocess
import sys


def version(text: str) -> tuple[int, ...]:
    return tuple(int(part) for part in text.split("."))


def main() -> int:
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--locked"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    meta = json.loads(out)
    packages = {p["id"]: p for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    members = set(meta["workspace_members"])
    seen: set[str] = set()
    stack = list(members)
    while stack:
        pid = stack.pop()
        if pid in seen:
            continue
        seen.add(pid)
        for dep in nodes[pid]["deps"]:
            if any(kind["kind"] is None for kind in dep["dep_kinds"]):
                stack.append(dep["pkg"])
    needed: dict[tuple[int, ...], list[str]] = {}
    for pid in seen - members:
        rv = packages[pid].get("rust_version")
        if rv:
            needed.setdefault(version(rv), []).append(
                f"{packages[pid]['name']} {packages[pid]['version']}"
            )
    claimed = {packages[m]["name"]: packages[m].get("rust_version") for m in members}
    top = max(needed)
    print(
        f"the locked graph needs Rust {'.'.join(map(str, top))} ({', '.join(sorted(needed[top]))})"
    )
    bad = {name: rv for name, rv in claimed.items() if rv is None or version(rv) < top}
    if bad:
        print(f"error: these crates claim less than that: {bad}", file=sys.stderr)
        return 1
    print(f"every workspace crate claims at least that: {sorted(set(claimed.values()))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
