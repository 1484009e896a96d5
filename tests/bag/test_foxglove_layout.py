"""config/foxglove_layout.json: every panel placed, every topic recorded, every message path
resolving to values a Plot can draw, on messages the nodes really publish."""

import json
import re
from pathlib import Path

from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.events import EpisodeEnded, EpisodeRecord
from swarm_nf_ros.ros.recorder import system_topics
from swarm_nf_ros.ros.topics import MARKERS

LAYOUT = Path(__file__).parent.parent.parent / "config" / "foxglove_layout.json"
_STEP = re.compile(r'\.(\w+)|\[(\d+|:)\]|\{(\w+)=="([^"]*)"\}')


def _samples():
    """One message per topic kind, built by the nodes' own converters."""
    end = EpisodeEnded(EpisodeRecord(episode=3, steps=57, capped=False, arrivals=(50, 57),
                                     timeouts=0))
    return {
        "/agent_0/reward": convert.reward_msg(10**9, -0.5, convert.Status.TRAVELLING, 3),
        "/agent_1/reward": convert.reward_msg(10**9, 1.0, convert.Status.TRAVELLING, 3),
        "/agent_0/diagnostics": convert.diagnostics_msg(10**9, "agent_0", 0.25, 3.5, [4, 5], 7, 3),
        "/agent_1/diagnostics": convert.diagnostics_msg(10**9, "agent_1", -0.1, 2.0, [3, 3], 6, 3),
        "/swarm/episode": convert.event_msg(10**9, end),
    }


def _evaluate(msg, path):
    """The values a Foxglove message path (the subset the layout uses) selects in ``msg``."""
    values = [msg]
    at = 0
    while at < len(path):
        m = _STEP.match(path, at)
        assert m is not None, f"cannot read {path[at:]!r} in {path!r}"
        field, index, key, want = m.groups()
        if field is not None:
            assert all(hasattr(v, field) for v in values), f"{path}: no field {field!r}"
            values = [getattr(v, field) for v in values]
        elif index == ":":
            values = [item for v in values for item in v]
        elif index is not None:
            values = [v[int(index)] for v in values]
        else:
            values = [v for v in values if str(getattr(v, key)) == want]
        at = m.end()
    return values


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def test_the_foxglove_layout_shows_what_the_bag_records():
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    assert sorted(_leaves(layout["layout"])) == sorted(panels)
    recorded = {topic for topic, _, _ in system_topics(2)}
    three_d = panels["3D!swarm"]
    assert three_d["followTf"] == convert.FRAME_ID
    assert three_d["topics"][MARKERS]["visible"] and set(three_d["topics"]) <= recorded
    samples = _samples()
    plotted = []
    for panel_id, config in panels.items():
        paths = [p["value"] for p in config.get("paths", [])]
        paths += [config["topicPath"]] if "topicPath" in config else []
        for path in paths:
            topic = next(t for t in sorted(recorded, key=len, reverse=True) if path.startswith(t))
            values = _evaluate(samples[topic], path[len(topic):])
            assert len(values) == 1, (panel_id, path, values)
            if panel_id.startswith("Plot!"):
                plotted.append((path, float(values[0])))  # a number, or a string of one
    assert dict(plotted) == {
        "/agent_0/reward.vector.x": -0.5, "/agent_1/reward.vector.x": 1.0,
        '/agent_0/diagnostics.status[0].values[:]{key=="td_error"}.value': 0.25,
        '/agent_1/diagnostics.status[0].values[:]{key=="td_error"}.value': -0.1,
        '/agent_0/diagnostics.status[0].values[:]{key=="rules"}.value': 7,
        '/agent_1/diagnostics.status[0].values[:]{key=="rules"}.value': 6,
    }
