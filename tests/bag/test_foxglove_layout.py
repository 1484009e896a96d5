"""``swarm-nf layout``: the shipped config/foxglove_layout.json is its output for paper-b-swarm;
every panel reads only keys Foxglove or Lichtblick read, and every plotted path resolves on the
messages of a real recorded bag, at timestamps inside the bag's time range."""

import json
import re
from pathlib import Path

import pytest
from mcap.reader import make_reader

from swarm_nf_ros.cli import main
from swarm_nf_ros.foxglove_layout import TIMESTAMP_METHOD, foxglove_layout
from swarm_nf_ros.ros.names import FRAME_ID, MARKERS
from swarm_nf_ros.scenarios import resolve
from tests.bag.strict_ros2msg import decode, parse_schema

ROOT = Path(__file__).parent.parent.parent
LAYOUT = ROOT / "config" / "foxglove_layout.json"
_STEP = re.compile(r'\.(\w+)|\[(\d+|:)\]|\{(\w+)=="([^"]*)"\}')

_TITLES = {"foxglovePanelTitle", "lichtblickPanelTitle"}
# The keys each panel reads (Lichtblick's packages/suite-base/src/panels: Plot/utils/config.ts
# PlotConfig and PlotPath, StateTransitions/types.ts, RawMessagesCommon/types.ts,
# ThreeDeeRender/IRenderer.ts RendererConfig; Foxglove's packages/studio-base/src/panels the same,
# but for xAxisLabel). The title keys: util/layout.ts PANEL_TITLE_CONFIG_KEY of each.
_READ = {
    "Plot": {"paths", "minXValue", "maxXValue", "minYValue", "maxYValue", "showLegend",
             "legendDisplay", "showPlotValuesInLegend", "showXAxisLabels", "showYAxisLabels",
             "isSynced", "xAxisVal", "xAxisPath", "xAxisLabel", "yAxisLabel",
             "followingViewWidth", "sidebarDimension"},
    "StateTransitions": {"isSynced", "paths", "xAxisMaxValue", "xAxisMinValue", "xAxisRange",
                         "xAxisLabel", "showPoints"},
    "RawMessages": {"diffEnabled", "diffMethod", "diffTopicPath", "expansion",
                    "showFullMessageForDiff", "topicPath", "fontSize"},
    "3D": {"cameraState", "followTf", "followMode", "scene", "publish", "transforms", "topics",
           "layers", "imageMode"},
}
_PATH_READ = {"Plot": {"value", "enabled", "color", "label", "timestampMethod", "showLine",
                       "lineSize"},
              "StateTransitions": {"color", "value", "label", "enabled", "timestampMethod"}}
_SCENE_READ = {"enableStats", "backgroundColor", "labelScaleFactor", "ignoreColladaUpAxis",
               "meshUpAxis", "mainLightMode", "directionalLightIntensity",
               "hemisphereLightIntensity", "transforms", "syncCamera", "topicsVisible"}
_SCENE_TRANSFORMS_READ = {"editable", "showLabel", "labelSize", "axisScale", "lineWidth",
                          "lineColor", "enablePreloading", "maxPreloadMessages"}


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def _paths(config):
    """(path, timestamp method) of every message path a panel reads."""
    out = [(p["value"], p["timestampMethod"]) for p in config.get("paths", [])]
    return out + ([(config["topicPath"], None)] if "topicPath" in config else [])


def _evaluate(msg, path):
    """The values a Foxglove message path (the subset the layout uses) selects in a message
    decoded to nested dicts."""
    values = [msg]
    at = 0
    while at < len(path):
        m = _STEP.match(path, at)
        assert m is not None, f"cannot read {path[at:]!r} in {path!r}"
        field, index, key, want = m.groups()
        if field is not None:
            assert all(field in v for v in values), f"{path}: no field {field!r}"
            values = [v[field] for v in values]
        elif index == ":":
            values = [item for v in values for item in v]
        elif index is not None:
            values = [v[int(index)] for v in values if int(index) < len(v)]
        else:
            values = [v for v in values if str(v[key]) == want]
        at = m.end()
    return values


def test_the_shipped_layout_is_swarm_nf_layouts_output_for_paper_b_swarm(tmp_path, capsys):
    out = tmp_path / "layout.json"
    assert main(["layout", "--scenario", "paper-b-swarm", "--out", str(out)]) == 0
    assert "paper-b-swarm: a Foxglove layout for 2 agent(s)" in capsys.readouterr().out
    assert out.read_text() == LAYOUT.read_text(), "regenerate: swarm-nf layout --scenario " \
        "paper-b-swarm --out config/foxglove_layout.json"
    assert main(["layout", "--config", str(ROOT / "config" / "example_16.yaml")]) == 0
    sixteen = json.loads(capsys.readouterr().out)  # no --out: the layout on stdout
    labels = [p["label"] for p in sixteen["configById"]["Plot!rewards"]["paths"]]
    assert labels == [f"agent {i}" for i in range(16)]


def test_bad_layout_arguments_are_one_line_errors(tmp_path, capsys):
    for argv, message in (
        (["--scenario", "paper-z"], "unknown scenario"),
        (["--config", str(tmp_path / "none.yaml")], "none.yaml: cannot read"),
        (["--out", str(tmp_path / "missing" / "x.json")], "cannot write the layout"),
    ):
        assert main(["layout", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("ERROR: ") and message in err[0], err
    assert list(tmp_path.iterdir()) == []  # nothing half-written


@pytest.mark.parametrize("config", [None, "config/example_16.yaml"])
def test_every_panel_reads_only_keys_the_apps_read_and_has_a_title(config):
    scenario = resolve(None if config else "paper-b-swarm", ROOT / config if config else None,
                       [])
    layout = foxglove_layout(scenario)
    panels = layout["configById"]
    assert sorted(_leaves(layout["layout"])) == sorted(panels)
    for panel_id, panel in panels.items():
        kind = panel_id.split("!")[0]
        assert _TITLES <= panel.keys() and panel["foxglovePanelTitle"], panel_id
        assert panel.keys() - _TITLES <= _READ[kind], (panel_id, panel.keys() - _READ[kind])
        for p in panel.get("paths", []):
            assert p.keys() <= _PATH_READ[kind] and p["timestampMethod"] == TIMESTAMP_METHOD
    scene = panels["3D!swarm"]["scene"]
    assert scene.keys() <= _SCENE_READ
    assert scene.get("transforms", {}).keys() <= _SCENE_TRANSFORMS_READ
    assert panels["3D!swarm"]["transforms"] == {f"frame:{FRAME_ID}": {"visible": False}}
    n = scenario.world.n_agents
    for plot in ("Plot!rewards", "Plot!td_error", "Plot!rules"):
        assert [p["label"] for p in panels[plot]["paths"]] == [f"agent {i}" for i in range(n)]
    grid = panels["3D!swarm"]["layers"]["grid"]
    assert grid["size"] == grid["divisions"] == max(scenario.world.width, scenario.world.height)


# --- on real recorded bags ---------------------------------------------------------------------

RECORDED = {  # a preset with 2 agents and the 16-agent example, short
    2: ("paper-b-swarm", None, ["world.max_steps=40"]),
    16: (None, ROOT / "config" / "example_16.yaml", ["world.max_steps=25"]),
}


@pytest.fixture(scope="module", params=sorted(RECORDED), ids=lambda n: f"{n}-agents")
def recorded(request, tmp_path_factory):
    """(scenario, {topic: [(log time, decoded message)]}, (first, last) log time) of a run."""
    from swarm_nf_ros.ros.testing import running_system

    name, config, overrides = RECORDED[request.param]
    root = tmp_path_factory.mktemp("bags")
    with running_system(name or "", config=config, episodes=2, seed=1, overrides=overrides,
                        bag_root=root, bag_name="layout") as system:
        result = system.wait_finished(timeout_s=120)
    assert result.error is None
    scenario = resolve(name, config, overrides)
    assert scenario.world.n_agents == request.param
    messages: dict[str, list] = {}
    with open(next(result.bag.glob("*.mcap")), "rb") as fh:
        reader = make_reader(fh)
        stats = reader.get_summary().statistics
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            root_name, defs = parse_schema(schema.name, schema.data.decode())
            messages.setdefault(channel.topic, []).append(
                (message.log_time, decode(root_name, defs, message.data)))
    return scenario, messages, (stats.message_start_time, stats.message_end_time)


def _timestamp(log_time, msg, method):
    if method == "headerStamp":
        stamp = msg["header"]["stamp"]
        return stamp["sec"] * 10**9 + stamp["nanosec"]
    return log_time


def _out_of_range(layout, messages, span):
    """Every (path, timestamp) a panel would place outside the bag's [start, end]."""
    start, end = span
    bad = []
    for panel in layout["configById"].values():
        for path, method in _paths(panel):
            topic = path[:path.index(".")]
            for log_time, msg in messages[topic]:
                t = _timestamp(log_time, msg, method)
                if not start <= t <= end:
                    bad.append((path, t))
    return bad


def test_every_plotted_path_resolves_on_the_bags_messages(recorded):
    scenario, messages, _span = recorded
    layout = foxglove_layout(scenario)
    for panel_id, panel in layout["configById"].items():
        for path, _method in _paths(panel):
            topic = path[:path.index(".")]
            assert len(messages.get(topic, [])) > 2, (panel_id, topic)
            for _log_time, msg in messages[topic]:
                values = _evaluate(msg, path[len(topic):])
                assert len(values) == 1, (panel_id, path, values)
                if panel_id.startswith("Plot!"):
                    float(values[0])  # a number, or a string of one, as Plot draws it
    three_d = layout["configById"]["3D!swarm"]
    assert set(three_d["topics"]) <= messages.keys() and three_d["topics"][MARKERS]["visible"]
    frames = {m["header"]["frame_id"] for _, arr in messages[MARKERS] for m in arr["markers"]}
    assert frames == {three_d["followTf"]}


def test_every_plotted_timestamp_lies_in_the_bags_time_range(recorded):
    scenario, messages, span = recorded
    layout = foxglove_layout(scenario)
    assert _out_of_range(layout, messages, span) == []
    # The check can fail: the same layout by header stamp (sim time from 0) is out of range.
    by_stamp = json.loads(json.dumps(layout).replace(
        f'"timestampMethod": "{TIMESTAMP_METHOD}"', '"timestampMethod": "headerStamp"'))
    stamped = sum(len(p.get("paths", [])) for p in by_stamp["configById"].values())
    assert stamped == 3 * scenario.world.n_agents + 1
    assert len(_out_of_range(by_stamp, messages, span)) > 0
