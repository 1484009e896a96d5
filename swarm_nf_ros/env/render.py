"""The arena and its agents as an RGB array, drawn with numpy alone, and a matplotlib window
that shows it (``render_mode="human"``).

y points up, as in the arena: row 0 of the array is the top edge. On the grid one cell is
``scale`` pixels wide; in continuous space one arena unit is.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from swarm_nf_ros.config import WorldConfig
from swarm_nf_ros.world import Position

__all__ = ["AGENT_COLOURS", "HumanWindow", "interactive_backend", "render_rgb"]

_log = logging.getLogger("swarm_nf_ros.env")

BACKGROUND = (255, 255, 255)
GOAL = (170, 230, 170)
WALL = (70, 70, 70)
AGENT_COLOURS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (214, 39, 40), (255, 127, 14), (148, 103, 189),
    (44, 160, 44), (140, 86, 75), (227, 119, 194), (23, 190, 207),
)
"""Agent i is drawn in colour i (modulo the list); an arrived agent in a paler shade of it."""


def render_rgb(
    world: WorldConfig,
    positions: Mapping[str, Position],
    travelling: Sequence[str],
    agents: Sequence[str],
    scale: int = 8,
) -> np.ndarray:
    """An (height * scale, width * scale, 3) uint8 picture: goal areas, obstacles and walls,
    and every agent of ``agents`` that has a position (``travelling`` ones solid)."""
    grid = world.space == "grid"
    # arena coordinates of every pixel centre; a grid cell x spans [x - 0.5, x + 0.5]
    offset = 0.5 if grid else 0.0
    u = (np.arange(world.width * scale) + 0.5) / scale + offset
    v = world.height + offset - (np.arange(world.height * scale) + 0.5) / scale
    xs, ys = np.meshgrid(u, v)
    image = np.empty((*xs.shape, 3), dtype=np.uint8)
    image[:] = BACKGROUND
    pad = 0.5 if grid else 0.0
    for g in world.goals:
        image[_in_rect(xs, ys, g.bounds, pad)] = GOAL
    for o in world.obstacles:
        image[_in_rect(xs, ys, o.bounds, 0.0)] = WALL
    for a, b in world.walls:
        image[_segment_distance(xs, ys, a, b) <= 0.75 / scale] = WALL
    radius = 0.45 if grid else max(world.agent_radius, 0.5)
    live = set(travelling)
    for i, agent in enumerate(agents):
        if agent not in positions:
            continue
        px, py = positions[agent]
        colour = np.array(AGENT_COLOURS[i % len(AGENT_COLOURS)], dtype=float)
        if agent not in live:
            colour = colour + (255.0 - colour) * 0.6
        disc = (xs - px) ** 2 + (ys - py) ** 2 <= radius * radius
        image[disc] = colour.astype(np.uint8)
    return image


def _in_rect(
    xs: np.ndarray, ys: np.ndarray, bounds: tuple[float, float, float, float], pad: float
) -> np.ndarray:
    x0, x1, y0, y1 = bounds
    mask: np.ndarray = (xs >= x0 - pad) & (xs <= x1 + pad) & (ys >= y0 - pad) & (ys <= y1 + pad)
    return mask


def _segment_distance(
    xs: np.ndarray, ys: np.ndarray, a: tuple[float, float], b: tuple[float, float]
) -> np.ndarray:
    ex, ey = b[0] - a[0], b[1] - a[1]
    ee = ex * ex + ey * ey
    s = np.zeros_like(xs) if ee == 0.0 else np.clip(((xs - a[0]) * ex + (ys - a[1]) * ey) / ee,
                                                    0.0, 1.0)
    distance: np.ndarray = np.hypot(xs - (a[0] + s * ex), ys - (a[1] + s * ey))
    return distance


def interactive_backend() -> str | None:
    """matplotlib's backend if it can open a window, else None (no display: matplotlib falls
    back to a non-interactive backend such as agg)."""
    import matplotlib
    from matplotlib.backends.registry import BackendFilter, backend_registry

    backend = str(matplotlib.get_backend()).lower()
    interactive: list[str] = backend_registry.list_builtin(  # type: ignore[no-untyped-call]
        BackendFilter.INTERACTIVE)
    return backend if backend in interactive else None


class HumanWindow:
    """A matplotlib window that shows each picture it is given, then lets the GUI run for one
    frame (``1 / fps`` s). Without an interactive backend it logs one warning line, once, and
    shows nothing."""

    def __init__(self, title: str, fps: float) -> None:
        self.title = title
        self.interval = 1.0 / fps
        self.figure: Any = None
        self._image: Any = None
        self._headless = False

    def show(self, image: np.ndarray) -> None:
        if self._headless:
            return
        if self.figure is None:
            if not self._open(image):
                return
        else:
            self._image.set_data(image)
        canvas = self.figure.canvas
        canvas.draw_idle()
        canvas.flush_events()
        canvas.start_event_loop(self.interval)

    def _open(self, image: np.ndarray) -> bool:
        if interactive_backend() is None:
            import matplotlib

            self._headless = True
            _log.warning("render_mode='human': matplotlib has no display here (backend %s); "
                         "nothing is drawn (render_mode='rgb_array' returns the pictures)",
                         matplotlib.get_backend())
            return False
        import matplotlib.pyplot as plt

        self.figure, ax = plt.subplots(num=self.title)
        self._image = ax.imshow(image, interpolation="nearest")
        ax.set_axis_off()
        self.figure.tight_layout()
        plt.show(block=False)
        return True

    def close(self) -> None:
        if self.figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self.figure)
            self.figure = None
