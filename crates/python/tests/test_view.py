"""An MCAP file the program writes, read by an independent reader (the `mcap` package)."""

import json

import pytest

from conftest import CONFIGS

mcap_reader = pytest.importorskip("mcap.reader", reason="pip install mcap (CI installs it)")


def test_foxgloves_schemas_on_every_channel(run_program, tmp_path):
    o = run_program("run", CONFIGS / "scenarios/fig7.toml", "--out", tmp_path / "out", "--mcap", tmp_path / "fig7.mcap")
    assert o.returncode == 0, o.stderr
    counts, schemas, robot = {}, {}, None
    with open(tmp_path / "fig7.mcap", "rb") as f:
        reader = mcap_reader.make_reader(f)
        stats = reader.get_summary().statistics
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            json.loads(schema.data)  # every schema is JSON Schema
            if channel.topic == "/scene/robot" and robot is None:
                robot = json.loads(message.data)
    assert schemas["/tf"] == ("foxglove.FrameTransform", "jsonschema", "json")
    assert schemas["/scene/robot"] == ("foxglove.SceneUpdate", "jsonschema", "json")
    assert counts == {"/tf": 201, "/scene/world": 1, "/scene/robot": 201, "/scene/trail": 200, "/log": 4001}
    assert (stats.message_start_time, stats.message_end_time) == (0, 4_000_000_000)
    entity = robot["entities"][0]
    assert entity["frame_id"] == "base_link" and len(entity["arrows"]) == 9
