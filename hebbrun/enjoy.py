"""``hebbrun-enjoy``: watch a saved agent drive, on its own env or another variant of it.

    hebbrun-enjoy results/crash_count --arm raahn --repeat 0 --track oval --gif oval.gif
    hebbrun-enjoy results/crash_count --arm raahn --track oval --video oval.mp4
    hebbrun-enjoy <run folder> --arm ppo --env theta0=0.2 --episodes 5

The agent is :func:`hebbrun.load_agent` (its saved state in the run's learner; learning
off, deterministic policy). It drives the env of its arm, with ``--track`` / ``--env
key=value`` changed:

- an env with a tick simulation (the car track): one episode of ``--ticks`` ticks from
  the start pose, the policy acting on the same rangefinder activations
  ``hebbrun/CarTrack-v0`` returns; laps and crashes printed, ``--gif`` a replay drawn as
  the report's replays are (hebbrun.envs.render, Pillow);
- an env with a gymnasium factory (the double pendulum, cart-pole): ``--episodes``
  episodes; return and length printed, ``--gif`` the frames of the env's ``render()``.

``--video out.mp4`` writes the same frames as an H.264 MP4 through matplotlib's
``FFMpegWriter``, which needs the ``ffmpeg`` program (Debian: ``apt-get install ffmpeg``);
without it the command refuses in one line before driving. ``--gif`` and ``--video`` may be
given together.

Bad input (no such run, arm, repeat or env key, no ffmpeg for ``--video``) is one line
``hebbrun-enjoy: error: ...`` with exit code 2; nothing is written.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hebbrun.core.config import ConfigError
from hebbrun.core.declarations import TICK_SIM, env_declaration
from hebbrun.engine.api import SavedPolicy, load_agent
from hebbrun.engine.messages import one_line


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from hebbrun import __version__

    parser = argparse.ArgumentParser(prog="hebbrun-enjoy", description=__doc__.split("\n")[0])
    parser.add_argument("run", help="a run folder, or an experiment folder (its newest "
                        "complete run with saved agents)")
    parser.add_argument("--arm", default=None, help="the trained arm (default: the only one)")
    parser.add_argument("--repeat", type=int, default=0, help="which repeat's saved agent")
    parser.add_argument("--track", default=None, help="drive on this track (env.track)")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="another env key of the arm's env (repeatable)")
    parser.add_argument("--ticks", type=int, default=2000,
                        help="ticks of the episode on a tick simulation (default 2000)")
    parser.add_argument("--episodes", type=int, default=1,
                        help="episodes on a gymnasium env (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env's resets")
    parser.add_argument("--gif", type=Path, default=None, help="write a GIF of the drive")
    parser.add_argument("--video", type=Path, default=None, metavar="OUT.mp4",
                        help="write an MP4 of the drive (needs ffmpeg: matplotlib's "
                             "FFMpegWriter)")
    parser.add_argument("--every", type=int, default=10,
                        help="a GIF / video frame every N ticks")
    parser.add_argument("--fps", type=int, default=25, help="frames per second of the video")
    parser.add_argument("--version", action="version", version=f"hebbrun {__version__}")
    return parser.parse_args(argv)


def env_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """``--track`` and ``--env key=value`` as env keys (values parsed as YAML scalars)."""
    import yaml

    overrides: dict[str, Any] = {}
    for item in args.env:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--env: '{item}' is not KEY=VALUE")
        overrides[key] = yaml.safe_load(value)
    if args.track is not None:
        overrides["track"] = args.track
    return overrides


def check_video(path: Path | None) -> None:
    """ConfigError (one line) unless ``path`` is None or an ``.mp4`` that matplotlib's
    FFMpegWriter can write (the ffmpeg program is on the PATH)."""
    if path is None:
        return
    if path.suffix.lower() != ".mp4":
        raise ConfigError(f"--video: '{path}' is not an .mp4 file")
    from matplotlib.animation import FFMpegWriter

    if not FFMpegWriter.isAvailable():
        raise ConfigError("--video: writing an MP4 needs the ffmpeg program, which is not on "
                          "the PATH (matplotlib's FFMpegWriter; e.g. apt-get install ffmpeg), "
                          "or use --gif")


def write_video(path: Path, frames: list[np.ndarray], fps: int) -> Path:
    """Write RGB ``frames`` ((H, W, 3) uint8, all one size) as an H.264 MP4 with matplotlib's
    FFMpegWriter, one image pixel per video pixel; a partial file is removed on failure."""
    from matplotlib.animation import FFMpegWriter
    from matplotlib.figure import Figure

    height, width = frames[0].shape[:2]
    dpi = 100
    figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    ax = figure.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    image = ax.imshow(frames[0], interpolation="nearest")
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = FFMpegWriter(fps=max(1, int(fps)), codec="h264",
                          extra_args=["-pix_fmt", "yuv420p"])
    try:
        with writer.saving(figure, str(path), dpi):
            for frame in frames:
                image.set_data(frame)
                writer.grab_frame()
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return path


def drive_ticks(policy: SavedPolicy, env_cfg: Any, ticks: int, seed: int) -> dict[str, Any]:
    """One episode of ``ticks`` ticks on the env's tick simulation; returns the totals and
    the trajectory (positions, headings, crashed, activations)."""
    from hebbrun.core.rng import keys_from_seeds

    declared = env_declaration(env_cfg)
    sim = declared.make_sim(1, keys_from_seeds([np.random.SeedSequence(seed)]))
    sim.reset()
    trace: dict[str, list] = {"positions": [], "headings": [], "crashed": [], "activations": []}
    for _ in range(int(ticks)):
        action, _ = policy.predict(sim.activations, deterministic=True)
        sim.step(np.asarray(action))
        trace["positions"].append(np.array(sim.position[0]))
        trace["headings"].append(float(sim.heading[0]))
        trace["crashed"].append(bool(sim.crashed[0]))
        trace["activations"].append(np.array(sim.activations[0]))
    return {"ticks": int(ticks), "laps": float(abs(sim.lap_angle[0]) / 360.0),
            "crashes": int(sim.crashes[0]), "sim": sim,
            **{key: np.asarray(value) for key, value in trace.items()}}


def drive_episodes(policy: SavedPolicy, env_cfg: Any, episodes: int,
                   seed: int) -> dict[str, Any]:
    """``episodes`` episodes on the env's gymnasium factory; returns returns, lengths and
    the rendered frames (when the env renders)."""
    env = env_declaration(env_cfg).make_env()
    returns, lengths, frames = [], [], []
    for episode in range(int(episodes)):
        observation, _ = env.reset(seed=seed + episode)
        total, length, done = 0.0, 0, False
        while not done:
            action, _ = policy.predict(observation, deterministic=True)
            observation, reward, terminated, truncated, _ = env.step(action)
            total, length, done = total + float(reward), length + 1, terminated or truncated
            frame = env.render() if getattr(env, "render_mode", None) == "rgb_array" else None
            if frame is not None:
                frames.append(frame)
        returns.append(total)
        lengths.append(length)
    env.close()
    return {"returns": returns, "lengths": lengths, "frames": frames}


def run(args: argparse.Namespace) -> str:
    """Drive the saved agent; returns the line to print."""
    if args.ticks < 1 or args.episodes < 1 or args.every < 1 or args.fps < 1:
        raise ConfigError("--ticks, --episodes, --every, --fps: each must be at least 1")
    check_video(args.video)
    policy = load_agent(args.run, args.arm, args.repeat)
    env_cfg = policy.env_config(**env_overrides(args))
    declared = env_declaration(env_cfg)
    where = f"{policy.arm} r{policy.repeat} on {declared.label or declared.name}"
    wanted = [flag for flag, path in (("--gif", args.gif), ("--video", args.video)) if path]
    if TICK_SIM in declared.capabilities and declared.make_sim is not None:
        drive = drive_ticks(policy, env_cfg, args.ticks, args.seed)
        line = (f"{where}: {drive['ticks']:,} ticks, {drive['laps']:.2f} laps, "
                f"{drive['crashes']} crashes")
        track = getattr(drive["sim"], "track", None)
        if wanted and track is None:
            raise ConfigError(f"{wanted[0]}: env '{declared.name}' has no track to draw")
        from hebbrun.envs.render import replay_frames, write_gif

        if args.gif is not None:
            write_gif(args.gif, track, drive["positions"], drive["headings"],
                      drive["crashed"], drive["activations"], every=args.every)
            line += f"; gif: {args.gif}"
        if args.video is not None:
            frames = replay_frames(track, drive["positions"], drive["headings"],
                                   drive["crashed"], drive["activations"], every=args.every)
            write_video(args.video, [np.asarray(f.convert("RGB")) for f in frames], args.fps)
            line += f"; video: {args.video}"
        return line
    if declared.make_env is None:
        raise ConfigError(f"env.name: env '{declared.name}' declares neither a tick "
                          "simulation nor a gymnasium factory to drive")
    drive = drive_episodes(policy, env_cfg, args.episodes, args.seed)
    line = (f"{where}: {args.episodes} episode(s), mean return "
            f"{np.mean(drive['returns']):.2f}, mean length {np.mean(drive['lengths']):.1f}")
    if wanted and not drive["frames"]:
        raise ConfigError(f"{wanted[0]}: env '{declared.name}' renders no frames here")
    frames = drive["frames"][::args.every]
    if args.gif is not None:
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        args.gif.parent.mkdir(parents=True, exist_ok=True)
        images[0].save(args.gif, save_all=True, append_images=images[1:], duration=40, loop=0)
        line += f"; gif: {args.gif}"
    if args.video is not None:
        write_video(args.video, [np.asarray(f, dtype=np.uint8) for f in frames], args.fps)
        line += f"; video: {args.video}"
    return line


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``hebbrun-enjoy``)."""
    args = parse_args(argv)
    try:
        print(run(args))
    except ConfigError as err:
        print(f"hebbrun-enjoy: error: {one_line(str(err))}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())


def console() -> None:
    """The ``hebbrun-enjoy`` script: :func:`main`'s exit code."""
    sys.exit(main())
