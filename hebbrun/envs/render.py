"""Pictures of the car track: RGB frames, trajectory plots and GIF replays.

Every function takes a :class:`~hebbrun.envs.tracks.Track` plus plain arrays (positions,
headings, crash flags), so a report can draw a replay from saved run artifacts without a
simulator. Frames and GIFs are drawn with Pillow (fast, no display); trajectory plots with
matplotlib (Agg backend), axes in track units with y growing downwards as in the simulation.
No picture has a title unless asked for one (``plot_trajectory(title=...)``): a report sets
it in the caption, as a paper does; a GIF frame shows only its tick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from hebbrun.envs.tracks import Track

DEFAULT_SENSOR_ANGLES = -90.0 + 18.0 * np.arange(11)

_BACKGROUND = (255, 255, 255)
_WALL = (0, 0, 0)
_CAR = (220, 30, 30)
_CENTRE = (40, 90, 220)
_TRAIL = (150, 150, 150)
_CRASH = (230, 120, 0)


class _View:
    """Maps track units to pixels, keeping the aspect ratio, with a margin."""

    def __init__(self, track: Track, width: int, margin: float = 0.04):
        xmin, ymin, xmax, ymax = track.bounds
        span_x = max(xmax - xmin, 1e-9)
        span_y = max(ymax - ymin, 1e-9)
        pad = margin * max(span_x, span_y)
        self.x0 = xmin - pad
        self.y0 = ymin - pad
        self.scale = width / (span_x + 2 * pad)
        self.width = int(width)
        self.height = int(round((span_y + 2 * pad) * self.scale))

    def __call__(self, x: float, y: float) -> tuple[float, float]:
        return ((x - self.x0) * self.scale, (y - self.y0) * self.scale)


def _draw_track(draw: ImageDraw.ImageDraw, track: Track, view: _View) -> None:
    line_width = max(1, view.width // 400)
    for x1, y1, x2, y2 in track.walls:
        draw.line([view(x1, y1), view(x2, y2)], fill=_WALL, width=line_width)
    cx, cy = view(*track.centre)
    draw.line([(cx - 4, cy - 4), (cx + 4, cy + 4)], fill=_CENTRE, width=2)
    draw.line([(cx - 4, cy + 4), (cx + 4, cy - 4)], fill=_CENTRE, width=2)


def _draw_car(draw: ImageDraw.ImageDraw, view: _View, position: Sequence[float],
              heading: float, activations: np.ndarray | None, sensor_angles: np.ndarray,
              sensor_length: float) -> None:
    x, y = float(position[0]), float(position[1])
    px, py = view(x, y)
    if activations is not None:
        for act, rel in zip(np.asarray(activations, float), sensor_angles, strict=True):
            # Ray drawn up to the wall it sees (full length when it sees none); colour
            # from grey (nothing) to orange-red (wall close), as in the RAAHN display.
            d = sensor_length * (1.0 - float(act))
            a = math.radians(heading + float(rel))
            end = view(x + math.cos(a) * d, y + math.sin(a) * d)
            colour = (int(180 + 75 * act), int(180 - 100 * act), int(180 - 180 * act))
            draw.line([(px, py), end], fill=colour, width=1)
    r = max(3.0, view.width / 150)
    draw.ellipse([px - r, py - r, px + r, py + r], outline=_CAR, width=2)
    a = math.radians(heading)
    draw.line([(px, py), (px + math.cos(a) * 2.5 * r, py + math.sin(a) * 2.5 * r)],
              fill=_CAR, width=2)


def render_frame(
    track: Track,
    position: Sequence[float],
    heading: float,
    activations: np.ndarray | None = None,
    sensor_angles: np.ndarray = DEFAULT_SENSOR_ANGLES,
    sensor_length: float = 350.0,
    width: int = 600,
    trail: np.ndarray | None = None,
) -> np.ndarray:
    """An RGB frame of the track, the car, its sensor rays and optionally its trail.

    Args:
        track: the map.
        position: (2,) car position; heading: degrees.
        activations: (n_sensors,) activations to draw the rays (None: no rays).
        sensor_angles: ray directions relative to the heading, degrees.
        sensor_length: ray length in units.
        width: image width in pixels (height follows the track's aspect ratio).
        trail: optional (T, 2) past positions drawn as a grey polyline.

    Returns:
        (H, W, 3) uint8 array.
    """
    view = _View(track, width)
    image = Image.new("RGB", (view.width, view.height), _BACKGROUND)
    draw = ImageDraw.Draw(image)
    _draw_track(draw, track, view)
    if trail is not None and len(trail) > 1:
        draw.line([view(float(a), float(b)) for a, b in np.asarray(trail)], fill=_TRAIL,
                  width=1)
    _draw_car(draw, view, position, heading, activations, sensor_angles, sensor_length)
    return np.asarray(image, dtype=np.uint8)


def plot_trajectory(
    track: Track,
    positions: np.ndarray,
    crashed: np.ndarray | None = None,
    ax=None,
    title: str | None = None,
    path: str | Path | None = None,
):
    """Plot a run's path coloured by time with crashes marked.

    Args:
        track: the map.
        positions: (T, 2) car positions, one per tick.
        crashed: optional (T,) bool, True on ticks with a crash (marked with an x).
        ax: matplotlib axes to draw into (a new figure when None).
        title: axes title; None draws none (a report sets it in the caption instead).
        path: when given, the figure is saved there (PNG/SVG by suffix).

    Returns:
        The matplotlib Figure.
    """
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 5.6))
    else:
        fig = ax.figure
    ax.add_collection(LineCollection(track.walls.reshape(-1, 2, 2), colors="black",
                                     linewidths=1.2))
    ax.plot(*track.centre, marker="+", color="tab:blue", markersize=10, label="centre")
    if len(pos) > 1:
        segments = np.stack([pos[:-1], pos[1:]], axis=1)
        lc = LineCollection(segments, cmap="viridis", linewidths=1.5)
        lc.set_array(np.arange(len(segments)))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="tick", shrink=0.8)
    if len(pos):
        ax.plot(*pos[0], marker="o", color="tab:green", linestyle="none", label="start")
    if crashed is not None:
        c = np.asarray(crashed, dtype=bool).reshape(-1)[: len(pos)]
        if c.any():
            ax.plot(pos[c, 0], pos[c, 1], marker="x", color="tab:red", linestyle="none",
                    markersize=8, label=f"crash ({int(c.sum())})")
    xmin, ymin, xmax, ymax = track.bounds
    pad = 0.04 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymax + pad, ymin - pad)  # y grows downwards, as in the simulation
    ax.set_aspect("equal")
    ax.set_xlabel("x (units)")
    ax.set_ylabel("y (units, downwards)")
    if title:
        ax.set_title(title)
    ax.legend(loc="upper right", fontsize="small")
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig


def replay_frames(
    track: Track,
    positions: np.ndarray,
    headings: np.ndarray,
    crashed: np.ndarray | None = None,
    activations: np.ndarray | None = None,
    every: int = 10,
    width: int = 480,
    trail: int = 300,
) -> list[Image.Image]:
    """Pillow frames of a replay: one every ``every`` ticks, with a trail of past ticks.

    Args:
        positions: (T, 2); headings: (T,) degrees; crashed: optional (T,) bool (the car
            is ringed in orange on frames with a crash since the previous frame);
        activations: optional (T, n_sensors) to draw the sensor rays.
        trail: number of past ticks drawn behind the car.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    hdg = np.asarray(headings, dtype=np.float64).reshape(-1)
    if len(pos) != len(hdg):
        raise ValueError("positions and headings must have the same length")
    view = _View(track, width)
    base = Image.new("RGB", (view.width, view.height), _BACKGROUND)
    _draw_track(ImageDraw.Draw(base), track, view)
    frames = []
    step = max(1, int(every))
    c = None if crashed is None else np.asarray(crashed, dtype=bool).reshape(-1)
    for t in range(0, len(pos), step):
        frame = base.copy()
        draw = ImageDraw.Draw(frame)
        lo = max(0, t - trail)
        if t - lo >= 1:
            draw.line([view(*p) for p in pos[lo:t + 1]], fill=_TRAIL, width=1)
        act = None if activations is None else activations[t]
        _draw_car(draw, view, pos[t], float(hdg[t]), act, DEFAULT_SENSOR_ANGLES, 350.0)
        if c is not None and c[max(0, t - step + 1):t + 1].any():
            px, py = view(*pos[t])
            r = max(6.0, view.width / 60)
            draw.ellipse([px - r, py - r, px + r, py + r], outline=_CRASH, width=3)
        draw.text((5, 5), f"tick {t}", fill=(0, 0, 0))
        frames.append(frame)
    return frames


def write_gif(
    path: str | Path,
    track: Track,
    positions: np.ndarray,
    headings: np.ndarray,
    crashed: np.ndarray | None = None,
    activations: np.ndarray | None = None,
    every: int = 10,
    fps: int = 25,
    width: int = 480,
) -> Path:
    """Write a GIF replay of a run (see :func:`replay_frames`); returns the path."""
    frames = replay_frames(track, positions, headings, crashed, activations, every, width)
    if not frames:
        raise ValueError("no positions to replay")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(path, save_all=True, append_images=frames[1:],
                   duration=max(1, int(1000 / fps)), loop=0, optimize=False)
    return path
