"""Trajectory plots and GIF replays of trained car agents from ``artifacts/*.npz``.

The drawing itself belongs to the car env (``hebbrun/envs/render.py``: a trajectory plot
and a GIF writer taking a Track and the arrays); this module finds the arrays and the track
of a run and calls them. If the env's render functions are not there, it says so and draws
nothing. As the report's figures, the pictures carry no title unless asked
(``hebbrun-report --replay RUN --titles``): each one's title is its caption in
``captions.md`` beside them (always written), which shows every picture with it.
"""

from __future__ import annotations

import importlib
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hebbrun.report import configs
from hebbrun.report.load import ReportInputError, read_run

RENDER_UNAVAILABLE = "render functions not available"
#: the file beside the pictures that shows each with its caption (its title)
CAPTIONS = "captions.md"
TRAJECTORY_ARRAYS = ("position", "heading", "crashed")


@dataclass
class ReplayResult:
    """What ``--replay`` produced (paths) and why anything was skipped (messages)."""

    written: list[Path] = field(default_factory=list)
    messages: list[str] = field(default_factory=list)


def render_functions() -> tuple[Any, Any, Any] | None:
    """(track loader, trajectory plot, GIF writer) from the car env, or None if absent.

    Looked up at call time (``hebbrun.envs.tracks.load_track``,
    ``hebbrun.envs.render.plot_trajectory`` and ``write_gif``), so the report still works,
    and says why it drew nothing, in a checkout without them.
    """
    try:
        render = importlib.import_module("hebbrun.envs.render")
        tracks = importlib.import_module("hebbrun.envs.tracks")
    except ImportError:
        return None
    functions = (getattr(tracks, "load_track", None), getattr(render, "plot_trajectory", None),
                 getattr(render, "write_gif", None))
    return None if any(f is None for f in functions) else functions


def track_name(config: dict[str, Any], arm: str) -> str | None:
    """The track of an arm, from its resolved env config (:func:`configs.arm_configs`)."""
    env = configs.arm_configs(config).get(arm, {}).get("env") or {}
    return env.get("track") or (config.get("env") or {}).get("track")


def trajectory_files(run_dir: Path) -> list[Path]:
    """``artifacts/<arm>_r<repeat>.npz`` files holding the trajectory arrays."""
    folder = Path(run_dir) / "artifacts"
    if not folder.is_dir():
        return []
    files = []
    for path in sorted(folder.glob("*_r*.npz")):
        with load_arrays(path) as arrays:
            if all(name in arrays for name in TRAJECTORY_ARRAYS):
                files.append(path)
    return files


def load_arrays(path: Path) -> Any:
    """``np.load`` of an artifact (arrays only: a file of a run folder is data, never code,
    so no pickles); ReportInputError naming it when it is no .npz of arrays."""
    try:
        with open(path, "rb") as handle:
            magic = handle.read(4)
        if magic != b"PK\x03\x04":  # anything else np.load would take for a pickle
            raise ReportInputError(path, "unreadable (not an .npz of arrays: no zip archive)")
        return np.load(path, allow_pickle=False)
    except ReportInputError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        reason = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise ReportInputError(path, f"unreadable (not an .npz of arrays: {reason})") from None


def trajectory_arrays(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position (T, 2), heading (T,), crashed (T,) bool) of a trajectory artifact;
    ReportInputError naming the file when they are not arrays of those shapes."""
    try:
        with load_arrays(path) as arrays:
            position, heading, crashed = (np.asarray(arrays[k]) for k in TRAJECTORY_ARRAYS)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:  # a bad member
        reason = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise ReportInputError(path, f"unreadable ({reason})") from None
    steps = len(position) if position.ndim else -1
    if (position.ndim != 2 or position.shape[1] != 2 or heading.shape != (steps,)
            or crashed.shape != (steps,)):
        raise ReportInputError(path, f"not a trajectory: position {position.shape}, heading "
                                     f"{heading.shape}, crashed {crashed.shape} (expected "
                                     "(T, 2), (T,), (T,))")
    numeric = all(np.issubdtype(a.dtype, np.number) or a.dtype == bool
                  for a in (position, heading, crashed))
    if not numeric or not (np.isfinite(position).all() and np.isfinite(heading).all()):
        raise ReportInputError(path, "not a trajectory: non-numeric or non-finite values")
    return position.astype(float), heading.astype(float), crashed.astype(bool)


def _close(figure: Any) -> None:
    """plot_trajectory makes pyplot figures; close them so a long report does not leak."""
    import matplotlib.pyplot as plt

    plt.close(figure)


def replay(run_dir: Path, out_dir: Path, titles: bool = False) -> ReplayResult:
    """Draw a trajectory PNG and a GIF per trajectory artifact of ``run_dir`` into
    ``out_dir``, and ``captions.md`` showing each with its caption; ``titles`` also draws
    the PNG's title into the image (default: in the caption only)."""
    result = ReplayResult()
    run = read_run(Path(run_dir))
    files = trajectory_files(run.path)
    if not files:
        result.messages.append(f"{run.path / 'artifacts'}: no <arm>_r<repeat>.npz with "
                               f"{', '.join(TRAJECTORY_ARRAYS)}")
        return result
    functions = render_functions()
    if functions is None:
        result.messages.append(f"{RENDER_UNAVAILABLE} (hebbrun.envs.render.plot_trajectory, "
                               "write_gif, hebbrun.envs.tracks.load_track); found "
                               f"{len(files)} trajectory file(s), nothing drawn")
        return result
    load_track, plot_trajectory, write_gif = functions
    # every file is read and checked before anything is drawn: bad input creates nothing
    drawable = []
    for path in files:
        arm = path.stem.rsplit("_r", 1)[0]
        name = track_name(run.config, arm)
        if name is None:
            result.messages.append(f"{path}: no env.track in config.yaml for arm {arm}")
            continue
        drawable.append((path, name, trajectory_arrays(path), load_track(name)))
    out_dir = Path(out_dir)
    if drawable:
        out_dir.mkdir(parents=True, exist_ok=True)
    captions = [f"# Replays of {run.experiment} {run.path.name}", ""]
    for path, name, (position, heading, crashed), track in drawable:
        png = out_dir / f"{path.stem}_trajectory.png"
        title = f"{run.experiment} {path.stem}: trajectory on {name}"
        figure = plot_trajectory(track, position, crashed=crashed, path=png,
                                 title=title if titles else None)
        _close(figure)
        gif = Path(write_gif(out_dir / f"{path.stem}.gif", track, position, heading,
                             crashed=crashed))
        captions += [f"![{title}]({png.name})", "", f"{title}.", "",
                     f"![{title}: replay]({gif.name})", "",
                     f"{title}: replay, one frame every 10 ticks (the car ringed in orange "
                     "after a crash).", ""]
        result.written += [png, gif]
    if drawable:
        (out_dir / CAPTIONS).write_text("\n".join(captions))
        result.written.append(out_dir / CAPTIONS)
    return result
