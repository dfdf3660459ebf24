"""`tsd eval --map M --json` and `tsd.evaluate(map=M)` build the same cell with the same defaults
(L, d_max, planner, runner, models, seeds) and give the same numbers."""

import json
import subprocess
from pathlib import Path

import pytest

import tsd

ROOT = Path(__file__).resolve().parent.parent
CLI = ROOT / "target" / "release" / "tsd"


@pytest.mark.parametrize("extra", [[], ["--paper"]])
def test_cli_and_python_evaluate_give_the_same_cell_with_their_defaults(extra) -> None:
    if not CLI.is_file():
        pytest.skip(f"{CLI} is not built (cargo build --release -p tsd-cli)")
    out = subprocess.run(
        [str(CLI), "eval", "--map", "corridor", "--trials", "6", "--json", "--no-picture", *extra],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    ).stdout
    cli = json.loads(out)
    py = tsd.evaluate(map="corridor", trials=6, paper=bool(extra))
    for key in (
        "sle_size",
        "max_subgoal_distance",
        "trials",
        "successes",
        "shortest_path_m",
        "mean_steps",
        "n_subgoals",
        "failures",
    ):
        assert cli[key] == py[key], f"{key}: CLI {cli[key]!r}, Python {py[key]!r}"
    assert cli["sle_size"] == 12.0 and cli["max_subgoal_distance"] == 4.0
    assert abs(cli["mean_object_travel_m"] - py["mean_object_travel_m"]) < 1e-9
