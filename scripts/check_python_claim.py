#!/usr/bin/env python3
"""Check that pyproject.toml claims only the Python versions CI tests.

CI runs on one interpreter (the machine's CPython). The claim `requires-python` must then be
exactly that minor version, so that the oldest and the newest Python it admits are the one
tested, and the classifiers must name it. Exits 1 with the reason otherwise.
Run from the repository: `python scripts/check_python_claim.py`.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path


def main() -> int:
    project = tomllib.loads(Path("pyproject.toml").read_text(encoding="utf-8"))["project"]
    claim = project["requires-python"]
    here = f"{sys.version_info.major}.{sys.version_info.minor}"
    nxt = f"{sys.version_info.major}.{sys.version_info.minor + 1}"
    wanted = {f">={here}", f"<{nxt}"}
    parts = {p.strip() for p in claim.split(",")}
    if parts != wanted:
        print(
            f"error: requires-python = {claim!r}, but CI tests only Python {here}: "
            f"claim '>={here},<{nxt}' or test the other versions",
            file=sys.stderr,
        )
        return 1
    named = {
        m.group(1)
        for c in project.get("classifiers", [])
        if (m := re.fullmatch(r"Programming Language :: Python :: (\d+\.\d+)", c))
    }
    if named != {here}:
        print(
            f"error: the classifiers name Python {sorted(named)}, CI tests {here}", file=sys.stderr
        )
        return 1
    print(f"pyproject claims Python {claim}, which is what CI tests ({sys.version.split()[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
