import logging
import warnings

import numpy as np

from swarm_nf_ros.env import parallel_env, render
from swarm_nf_ros.env.render import AGENT_COLOURS, BACKGROUND, GOAL, WALL

SCALE = 8


def _pixel(image, x, y, height, offset):
    """The pixel at the centre of arena point (x, y)."""
    col = int((x - offset) * SCALE)
    row = int((height + offset - y) * SCALE)
    return tuple(int(c) for c in image[row, col])


def test_render_is_none_without_a_render_mode():
    env = parallel_env("paper-a")
    env.reset()
    assert env.render() is None


def test_grid_render_shows_goal_agents_and_where_they_moved():
    env = parallel_env("paper-b-swarm", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (36 * SCALE, 36 * SCALE, 3) and image.dtype == np.uint8
    assert _pixel(image, 33, 33, 36, 0.5) == GOAL  # the goal area 31-36
    assert _pixel(image, 1, 4, 36, 0.5) == AGENT_COLOURS[0]
    assert _pixel(image, 3, 1, 36, 0.5) == AGENT_COLOURS[1]
    assert _pixel(image, 20, 10, 36, 0.5) == BACKGROUND
    env.step({"agent_0": 3, "agent_1": 0})  # right; up
    moved = env.render()
    assert _pixel(moved, 1, 4, 36, 0.5) == BACKGROUND
    assert _pixel(moved, 2, 4, 36, 0.5) == AGENT_COLOURS[0]
    assert _pixel(moved, 3, 2, 36, 0.5) == AGENT_COLOURS[1]


def test_continuous_render_shows_the_maze_walls():
    env = parallel_env("paper-II-swarm", render_mode="rgb_array")
    env.reset()
    image = env.render()
    assert image.shape == (36 * SCALE, 36 * SCALE, 3)
    assert _pixel(image, 8.5, 10.0, 36, 0.0) == WALL  # the first wall, x 8-9 from the bottom
    assert _pixel(image, 8.5, 32.0, 36, 0.0) == BACKGROUND  # its gap at the top
    assert _pixel(image, 35.5, 35.5, 36, 0.0) == GOAL
    assert _pixel(image, 1.0, 1.0, 36, 0.0) == AGENT_COLOURS[0]


def test_an_arrived_agent_is_drawn_pale():
    env = parallel_env("paper-a", render_mode="rgb_array",
                       overrides=["world.starts=[[35, 36]]"])
    env.reset()
    env.step({"agent_0": 3})
    assert env.agents == []
    pale = _pixel(env.render(), 36, 36, 36, 0.5)
    assert pale != AGENT_COLOURS[0] and all(p >= c for p, c in zip(pale, AGENT_COLOURS[0]))


def test_wall_segments_are_drawn_as_lines():
    env = parallel_env("paper-I-individual", render_mode="rgb_array",
                       overrides=["world.walls=[[[10, 0], [10, 20]]]"])
    env.reset()
    image = env.render()
    assert _pixel(image, 10.0, 5.0, 36, 0.0) == WALL
    assert _pixel(image, 10.0, 25.0, 36, 0.0) == BACKGROUND
    assert _pixel(image, 11.0, 5.0, 36, 0.0) == BACKGROUND


def test_human_mode_without_a_display_says_so_in_one_line_and_draws_nothing(monkeypatch, caplog):
    monkeypatch.setattr(render, "interactive_backend", lambda: None)
    env = parallel_env("paper-b-swarm", render_mode="human")
    with caplog.at_level(logging.WARNING, logger="swarm_nf_ros.env"):
        env.reset(seed=0)
        for _ in range(5):
            env.step({"agent_0": 3, "agent_1": 0})
        assert env.render() is None
    env.close()
    (record,) = caplog.records
    assert record.getMessage().startswith("render_mode='human': matplotlib has no display here")
    assert "\n" not in record.getMessage() and record.exc_info is None


def test_human_mode_shows_each_step_in_a_matplotlib_window(monkeypatch):
    import matplotlib.pyplot as plt

    monkeypatch.setattr(render, "interactive_backend", lambda: "tkagg")  # drawn on agg here
    shown = parallel_env("paper-b-swarm", render_mode="human")
    pictures = parallel_env("paper-b-swarm", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "FigureCanvasAgg is non-interactive")
        shown.reset(seed=0)
        pictures.reset(seed=0)
        window = shown._window
        assert window.figure is not None and plt.fignum_exists(window.figure.number)
        assert np.array_equal(window._image.get_array(), pictures.render())
        for action in (3, 3, 0):
            shown.step({"agent_0": action, "agent_1": 0})
            pictures.step({"agent_0": action, "agent_1": 0})
            assert np.array_equal(window._image.get_array(), pictures.render())
        assert shown.render() is None
    number = window.figure.number
    shown.close()
    assert not plt.fignum_exists(number)
