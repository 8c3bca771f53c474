"""Rendering: RGB frames, trajectory plots and GIF replays from plain arrays."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from hebbrun.envs.car_track import CarTrackSim  # noqa: E402
from hebbrun.envs.render import plot_trajectory, render_frame, write_gif  # noqa: E402
from hebbrun.envs.tracks import load_track  # noqa: E402


@pytest.fixture(scope="module")
def run():
    """A short recorded Braitenberg run on the default track (positions, headings, ...)."""
    track = load_track("cross")
    sim = CarTrackSim(track, 1)
    pos, hdg, crash, act = [], [], [], []
    for k in range(300):
        a = sim.activations
        u = 0.5 + 0.5 * (a[:, :5].sum(1) - a[:, 6:].sum(1))
        sim.step(u[:, None])
        pos.append(sim.position[0].copy())
        hdg.append(sim.heading[0])
        crash.append(k == 150)  # a fake crash flag, to see it marked
        act.append(sim.activations[0].copy())
    return track, np.array(pos), np.array(hdg), np.array(crash), np.array(act)


def test_render_frame_draws_walls_car_and_rays(run):
    track, pos, hdg, _, act = run
    bare = render_frame(track, pos[0], hdg[0], width=400)
    assert bare.shape[1] == 400 and bare.shape[2] == 3 and bare.dtype == np.uint8
    # Aspect ratio follows the track (about 4100 x 3100).
    assert 0.65 < bare.shape[0] / bare.shape[1] < 0.9
    assert (bare == 0).all(axis=2).sum() > 500  # black wall pixels
    assert ((bare[..., 0] > 200) & (bare[..., 1] < 60)).any()  # the red car
    rays = render_frame(track, pos[0], hdg[0], activations=act[0], width=400)
    assert (rays != bare).any()


def test_trajectory_plot_has_labelled_axes_and_marks_crashes(run, tmp_path):
    track, pos, _, crash, _ = run
    out = tmp_path / "traj.png"
    fig = plot_trajectory(track, pos, crash, path=out)
    ax = fig.axes[0]
    assert "units" in ax.get_xlabel() and "units" in ax.get_ylabel()
    assert ax.get_ylim()[0] > ax.get_ylim()[1]  # y grows downwards
    assert any("crash (1)" in t.get_text() for t in ax.get_legend().get_texts())
    assert out.stat().st_size > 1000
    assert ax.get_title() == ""  # no title unless asked: a report puts it in the caption
    titled = plot_trajectory(track, pos, crash, title="trajectory on raahn")
    assert titled.axes[0].get_title() == "trajectory on raahn"
    import matplotlib.pyplot as plt

    plt.close(fig)
    plt.close(titled)


def test_gif_replay(run, tmp_path):
    track, pos, hdg, crash, act = run
    path = write_gif(tmp_path / "replays" / "run.gif", track, pos, hdg, crash, act,
                     every=30, width=240)
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == 10
        assert gif.size[0] == 240
    with pytest.raises(ValueError):
        write_gif(tmp_path / "x.gif", track, pos, hdg[:-1])
