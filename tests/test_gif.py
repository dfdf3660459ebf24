"""`tsd.evaluate(gif=...)`: one trial replayed from its seed and written as an animated GIF."""

from __future__ import annotations

from pathlib import Path

import pytest
import tsd
from conftest import cli_eval


def test_evaluate_writes_the_gif_of_a_replayed_trial(tmp_path: Path) -> None:
    path = tmp_path / "corridor.gif"
    out = tsd.evaluate(map="corridor", trials=2, gif=path, gif_trial=1, gif_every=50)
    g = out["gif"]
    assert g["replay_matches_evaluation"] is True, g
    assert g["trial"] == 1 and g["seed"] == 1, g
    assert g["frames"] == -(-g["steps"] // 50) + 1, "ceil(steps / every) + 1 frames"
    data = path.read_bytes()
    assert data[:6] == b"GIF89a" and len(data) == g["bytes"]
    assert "trial_results" not in out
    # The CLI writes the same file and reports the same entry (one function, tsd-sim's).
    cli = cli_eval(
        "--map", "corridor", "--trials", "2", "--gif", str(path), "--gif-trial", "1",
        "--gif-every", "50",
    )  # fmt: skip
    assert cli["gif"] == g


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"gif_trial": 2}, "gif_trial"),
        ({"gif_every": 0}, "gif_every"),
        ({"gif": "no-such-folder/x.gif"}, "folder does not exist"),
    ],
)
def test_evaluate_refuses_bad_gif_arguments(
    kwargs: dict[str, object], words: str, tmp_path: Path
) -> None:
    args: dict[str, object] = {"gif": tmp_path / "x.gif", **kwargs}
    with pytest.raises(tsd.ConfigError, match=words):
        tsd.evaluate(map="corridor", trials=2, **args)  # type: ignore[arg-type]
