"""``tsd.evaluate(mcap=...)``: the first trial as MCAP, read back with the ``mcap`` reader
(PyPI): the schemas, the message counts, increasing log times, the report unchanged."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import tsd

mcap_reader = pytest.importorskip("mcap.reader", reason="mcap (PyPI) missing: pip install mcap")

ROOT = Path(__file__).resolve().parent.parent
DOOR_TURN = str(ROOT / "maps" / "buildings" / "door_turn.yaml")
PER_STEP = ("/scan", "/robot", "/box", "/tf", "/bodies")


def without_timing(report):
    return {k: v for k, v in report.items() if k not in ("wall_time_s", "mcap")}


def test_evaluate_writes_the_first_trial_as_mcap(tmp_path):
    path = tmp_path / "door_turn.mcap"
    plain = tsd.evaluate(DOOR_TURN, model="buildings12", trials=2, keep_trials=True)
    rep = tsd.evaluate(DOOR_TURN, model="buildings12", trials=2, keep_trials=True, mcap=path)
    assert without_timing(rep) == without_timing(plain)
    trial = rep["trial_results"][0]
    entry = rep["mcap"]
    assert entry["replay_matches_evaluation"] is True
    assert (entry["trial"], entry["seed"], entry["steps"]) == (0, 0, trial["steps"])

    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        by_topic = {c.topic: c for c in summary.channels.values()}
        times: dict[str, list[int]] = {t: [] for t in by_topic}
        last_box = None
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            json.loads(schema.data)  # a JSON schema
            times[channel.topic].append(message.log_time)
            if channel.topic == "/box":
                last_box = json.loads(message.data)
    schemas = {t: summary.schemas[c.schema_id].name for t, c in by_topic.items()}
    assert schemas == {
        "/map": "foxglove.SceneUpdate",
        "/plan": "foxglove.PosesInFrame",
        "/subgoals": "foxglove.SceneUpdate",
        "/scan": "foxglove.LaserScan",
        "/robot": "foxglove.PoseInFrame",
        "/box": "foxglove.PoseInFrame",
        "/tf": "foxglove.FrameTransform",
        "/bodies": "foxglove.SceneUpdate",
    }
    steps = trial["steps"]
    for t in PER_STEP:
        assert counts[by_topic[t].id] == steps + 1, t
        assert all(b > a for a, b in zip(times[t], times[t][1:], strict=False)), t
        assert times[t][-1] == steps * 200_000_000, t
    assert counts[by_topic["/map"].id] == 1
    assert counts[by_topic["/plan"].id] == 1 + trial["replans"]
    assert sum(counts.values()) == entry["messages"]
    # The trial succeeded: its last box pose is within the success radius of the goal.
    goal = tsd.load_map(DOOR_TURN).goal
    p = last_box["pose"]["position"]
    assert trial["success"] and (p["x"] - goal[0]) ** 2 + (p["y"] - goal[1]) ** 2 < 0.5**2


def test_a_bad_mcap_path_is_refused_before_the_evaluation(tmp_path):
    missing = tmp_path / "no_such_folder" / "x.mcap"
    with pytest.raises(tsd.TsdError, match="mcap.*folder does not exist"):
        tsd.evaluate(DOOR_TURN, model="buildings12", trials=1, mcap=missing)
    with pytest.raises(tsd.TsdError, match="mcap.*not a file path"):
        tsd.evaluate(DOOR_TURN, model="buildings12", trials=1, mcap=tmp_path)
    assert not missing.parent.exists()
