"""A Foxglove layout for a scenario's run: the swarm in 3D, and every agent's reward, TD error
and rule count, with the episode events (``swarm-nf layout``).

The same layout serves a recorded bag and the live bridge (``swarm-nf run --foxglove``). Its
plots draw each message at its receive time (:data:`TIMESTAMP_METHOD`): the log time the
recorder wrote in the bag, the arrival time in the app when live, both wall-clock. The header
stamps are sim time (t x ``step_period``, 0 at the start), which Foxglove would plot against the
wall-clock start of the data and so draw out of view (docs/ros.md, "Time").

The keys are those Foxglove and Lichtblick read: a panel's title under ``foxglovePanelTitle``
(Foxglove) and ``lichtblickPanelTitle`` (Lichtblick); the 3D panel's frame axes under
``transforms["frame:<id>"]``; the grid as a ``foxglove.Grid`` layer.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import ScenarioConfig
from swarm_nf_ros.errors import SwarmNfError, describe_os_error
from swarm_nf_ros.ros.names import (
    EPISODE,
    FRAME_ID,
    MARKERS,
    POSES,
    diagnostics_topic,
    reward_topic,
)

__all__ = ["TIMESTAMP_METHOD", "TITLE_KEYS", "foxglove_layout", "layout_json", "write_layout"]

TIMESTAMP_METHOD = "receiveTime"
"""What the plots' x axis reads: the receive (log) time, not ``headerStamp`` (sim time)."""
TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")
"""Where Foxglove and Lichtblick read a panel's title."""
_FLOATING_LEGEND_AGENTS = 4
"""Up to this many agents the legend floats over the plot; beyond, it takes a column."""


def _titled(title: str, config: dict[str, Any]) -> dict[str, Any]:
    return {**{key: title for key in TITLE_KEYS}, **config}


def _plot(title: str, paths: list[tuple[str, str]], n_agents: int) -> dict[str, Any]:
    return _titled(title, {
        "paths": [{"value": value, "enabled": True, "timestampMethod": TIMESTAMP_METHOD,
                   "label": label} for value, label in paths],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating" if n_agents <= _FLOATING_LEGEND_AGENTS else "left",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "xAxisLabel": "wall-clock s since the start",
        "sidebarDimension": 240,
    })


def _diagnostic(index: int, key: str) -> str:
    return f'{diagnostics_topic(index)}.status[0].values[:]{{key=="{key}"}}.value'


def _three_d(scenario: ScenarioConfig) -> dict[str, Any]:
    w = scenario.world
    grid = w.space == "grid"
    # the arena's centre: cells 1..width (each 1 wide) on the grid, [0, width] in continuous space
    centre = [(w.width + 1) / 2, (w.height + 1) / 2] if grid else [w.width / 2, w.height / 2]
    side = max(w.width, w.height)
    return _titled(f"{scenario.name}: the arena and the agents ({MARKERS})", {
        "cameraState": {
            "perspective": True, "distance": round(side * 5 / 3, 3), "phi": 50,
            "thetaOffset": 30, "target": [*centre, 0], "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1], "fovy": 45, "near": 0.5, "far": 5000,
        },
        "followMode": "follow-none",
        "followTf": FRAME_ID,
        "scene": {"enableStats": False, "backgroundColor": "#f4f4f4"},
        "transforms": {f"frame:{FRAME_ID}": {"visible": False}},  # no axes at the arena's origin
        "topics": {MARKERS: {"visible": True}, POSES: {"visible": False}},
        "layers": {
            "grid": {
                "visible": True, "frameLocked": True, "label": "Grid", "instanceId": "grid",
                "layerId": "foxglove.Grid", "frameId": FRAME_ID,
                # one division per cell (grid) or per unit (continuous), over the longer side
                "size": side, "divisions": side, "lineWidth": 0.5, "color": "#24803380",
                "position": [*centre, 0], "rotation": [0, 0, 0],
            }
        },
        "publish": {
            "type": "point", "poseTopic": "/move_base_simple/goal",
            "pointTopic": "/clicked_point", "poseEstimateTopic": "/initialpose",
            "poseEstimateXDeviation": 0.5, "poseEstimateYDeviation": 0.5,
            "poseEstimateThetaDeviation": 0.26179939,
        },
        "imageMode": {},
    })


def foxglove_layout(scenario: ScenarioConfig) -> dict[str, Any]:
    """The layout (Foxglove's layout JSON, as "Import from file" reads it) for ``scenario``'s
    agents and arena."""
    n = scenario.world.n_agents
    agents = range(n)
    label = "agent {}".format
    panels: dict[str, Any] = {
        "3D!swarm": _three_d(scenario),
        "Plot!rewards": _plot(
            "reward r_t per agent (/agent_<i>/reward vector.x)",
            [(f"{reward_topic(i)}.vector.x", label(i)) for i in agents], n),
        "Plot!td_error": _plot(
            "TD error per agent (/agent_<i>/diagnostics td_error)",
            [(_diagnostic(i, "td_error"), label(i)) for i in agents], n),
        "Plot!rules": _plot(
            "fuzzy rules per agent (/agent_<i>/diagnostics rules)",
            [(_diagnostic(i, "rules"), label(i)) for i in agents], n),
        "StateTransitions!episode": _titled(f"episode events ({EPISODE})", {
            "paths": [{"value": f"{EPISODE}.status[0].message",
                       "timestampMethod": TIMESTAMP_METHOD, "label": "episode event"}],
            "isSynced": True,
        }),
        "RawMessages!episode": _titled(f"the latest episode event ({EPISODE})", {
            "topicPath": f"{EPISODE}.status[0]", "diffEnabled": False, "diffMethod": "custom",
            "diffTopicPath": "", "showFullMessageForDiff": False, "expansion": "all",
        }),
    }
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": "3D!swarm",
            "second": {
                "direction": "column",
                "first": {
                    "direction": "column",
                    "first": "Plot!rewards",
                    "second": {"direction": "column", "first": "Plot!td_error",
                               "second": "Plot!rules", "splitPercentage": 50},
                    "splitPercentage": 33,
                },
                "second": {"direction": "row", "first": "StateTransitions!episode",
                           "second": "RawMessages!episode", "splitPercentage": 60},
                "splitPercentage": 75,
            },
            "splitPercentage": 55,
        },
    }


def layout_json(scenario: ScenarioConfig) -> str:
    """:func:`foxglove_layout` as the text of a layout file."""
    return json.dumps(foxglove_layout(scenario), indent=2) + "\n"


def write_layout(scenario: ScenarioConfig, out: Path) -> None:
    """Write the layout file ``out`` (replacing one there) through a temporary file renamed into
    place, so a reader never sees half a layout; raises SwarmNfError naming the path."""
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(layout_json(scenario), encoding="utf-8")
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise SwarmNfError(f"{out}: cannot write the layout: {describe_os_error(exc)}") from None
