"""Every Python snippet of the README runs as written."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest
import tsd
from conftest import REPO

README = REPO / "README.md"


def snippets() -> list[str]:
    text = README.read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_snippets() -> None:
    assert len(snippets()) >= 4, "README.md lost its Python examples"


@pytest.mark.parametrize("index", range(len(snippets())))
def test_readme_snippet_runs(index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    code = snippets()[index]
    for name in re.findall(r'Policy\.load\("(\w+)"\)', code):
        if (
            name not in tsd.builtin_models()
            and not (REPO / "models" / f"{name}.safetensors").exists()
        ):
            pytest.skip(f"the snippet needs the shipped model {name}, which does not exist yet")
    if "tsd.ray" in code and importlib.util.find_spec("ray") is None:
        pytest.skip("the snippet needs Ray (pip install 'tsd[ray]')")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"README.md snippet {index}", "exec"), {"__name__": "__readme__"})
