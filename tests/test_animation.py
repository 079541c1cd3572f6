"""The moving picture of a resolution: written as GIF, MP4 or HTML, its frames where the UAVs are."""

import math
import re
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.animation import FFMpegWriter, FuncAnimation  # noqa: E402
from PIL import Image  # noqa: E402

from deconflict_opt import InvalidInputError, InvalidTypeError, Manoeuvre, Vehicle, animation, solve  # noqa: E402
from deconflict_opt.figures import LEGEND_MAX, time_span  # noqa: E402
from deconflict_opt.scenario import load_encounter  # noqa: E402
from deconflict_opt.units import NMI  # noqa: E402

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def fig7():
    """Figure 7 resolved by the optimiser: instantaneous manoeuvres (ideal vehicles), a fraction of a second."""
    return solve(load_encounter(EXAMPLES_DIR / "fig7.toml"))


def _clock(anim) -> float:
    return float(re.match(r"t = (\S+) s", anim.clock.get_text()).group(1))


def test_animate_is_a_matplotlib_animation_over_the_figures_time_span(fig7):
    anim = animation.animate(fig7, frames=7, fps=5)
    assert isinstance(anim, FuncAnimation) and anim.fps == 5
    assert len(anim.times) == 7 and anim.times[0] == 0.0 and anim.times[-1] == pytest.approx(time_span(fig7))
    # a bit after the closest approach: 1.5 times its time (instantaneous manoeuvres: no return legs)
    assert time_span(fig7) == pytest.approx(1.5 * fig7.separations[0].time)


def test_a_gif_is_written_with_its_frames(fig7, tmp_path):
    path = animation.save_animation(fig7, tmp_path / "a.gif", frames=4, fps=5)
    assert path == tmp_path / "a.gif"
    with Image.open(path) as gif:
        assert gif.n_frames == 4 and gif.size == (520, 440)  # 6.5 x 5.5 in at 80 dpi
        assert gif.info["duration"] == 200  # ms a frame at 5 per second
        gif.seek(3)
        assert len(np.unique(np.asarray(gif.convert("RGB")).reshape(-1, 3), axis=0)) > 10  # drawn, not blank


def test_the_html_holds_a_player_and_every_frame(fig7, tmp_path):
    path = animation.save_animation(fig7, tmp_path / "a.html", frames=3)
    text = path.read_text(encoding="utf-8")
    assert "<script" in text and "new Animation(" in text
    assert text.count("data:image/png;base64") == 3
    html = animation.animation_html(fig7, frames=3)  # what a notebook displays (its element ids its own)
    assert "new Animation(" in html and html.count("data:image/png;base64") == 3


@pytest.mark.parametrize("name, shown", [("a.avi", "'.avi'"), ("a.GIFF", "'.GIFF'"), ("movie", "'(none)'")])
def test_an_unknown_suffix_is_refused_naming_it(fig7, tmp_path, name, shown):
    with pytest.raises(InvalidInputError, match=re.escape(f"unknown animation format {shown}; expected one of "
                                                          ".gif, .mp4, .html")):
        animation.save_animation(fig7, tmp_path / name, frames=2)
    assert list(tmp_path.iterdir()) == []


def test_a_folder_is_refused(fig7, tmp_path):
    (tmp_path / "a.gif").mkdir()
    with pytest.raises(InvalidInputError, match="is a folder, not a file"):
        animation.check_target(tmp_path / "a.gif")


def test_mp4_without_ffmpeg_is_refused_naming_it(fig7, tmp_path, monkeypatch):
    monkeypatch.setattr(FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    with pytest.raises(InvalidInputError, match=r"writing \.mp4 needs ffmpeg, .* write a \.gif or \.html instead"):
        animation.save_animation(fig7, tmp_path / "a.mp4", frames=2)
    assert list(tmp_path.iterdir()) == []


def test_mp4_is_written_when_ffmpeg_is_there_and_refused_when_not(fig7, tmp_path):
    if FFMpegWriter.isAvailable():
        assert animation.save_animation(fig7, tmp_path / "a.mp4", frames=3).stat().st_size > 1000
    else:
        with pytest.raises(InvalidInputError, match="needs ffmpeg"):
            animation.save_animation(fig7, tmp_path / "a.mp4", frames=3)


def test_the_clock_advances_with_the_frames(fig7):
    anim = animation.animate(fig7, frames=5)
    shown = []
    for k in range(5):
        anim.show_frame(k)
        shown.append(_clock(anim))
    assert shown == pytest.approx([round(t, 1) for t in anim.times], abs=0.051)
    assert all(b > a for a, b in zip(shown, shown[1:]))
    assert animation.clock_text(75.0) == "t = 75.0 s (1:15)"


def test_the_uavs_are_where_their_manoeuvre_takes_them(fig7):
    # independently of Resolution.trajectory: an instantaneous manoeuvre is a straight line from t = 0,
    # position + speed (sin course, cos course) t
    anim = animation.animate(fig7, frames=6)
    enc = fig7.encounter
    for k in (0, 2, 5):
        anim.show_frame(k)
        t = anim.times[k]
        expected = np.array([[u.x + m.speed * math.sin(math.radians(m.course_deg)) * t,
                              u.y + m.speed * math.cos(math.radians(m.course_deg)) * t]
                             for u, m in zip(enc.uavs, fig7.manoeuvres)]) / NMI
        assert np.allclose(anim.markers.get_offsets(), expected, rtol=0, atol=1e-9)
        for i, circle in enumerate(anim.circles):  # the separation circle: radius d_min / 2 around the UAV
            assert np.allclose(circle.center, expected[i]) and circle.radius == pytest.approx(enc.d_min / 2 / NMI)
            track = anim.tracks[i].get_xydata()
            assert np.allclose(track[0], [enc.uavs[i].x / NMI, enc.uavs[i].y / NMI]) and np.allclose(track[-1], expected[i])
    # at the closest approach, 1 mi apart: the circles touch
    anim = animation.animate(fig7, frames=3, end=2 * fig7.separations[0].time)
    anim.show_frame(1)
    a, b = anim.markers.get_offsets()
    assert math.dist(a, b) == pytest.approx(anim.circles[0].radius + anim.circles[1].radius, rel=1e-6)


def test_a_dynamic_manoeuvre_is_drawn_as_flown(fig7):
    # a turn at 20 s and a return at 200 s of a 'paper' vehicle: the markers follow the fine simulation
    paper = replace(fig7.encounter, uavs=tuple(replace(u, vehicle=Vehicle.load("paper")) for u in fig7.encounter.uavs))
    u1, u2 = paper.uavs
    turn = Manoeuvre(u1.name, 75.0, u1.speed, 20.0, 0.0, "none", 200.0, 75.0 - u1.course_deg)
    hold = Manoeuvre(u2.name, u2.course_deg, u2.speed, 0.0, 0.0, "none", math.inf, 0.0)
    res = replace(fig7, encounter=paper, manoeuvres=(turn, hold), dynamic=True)
    anim = animation.animate(res, frames=5, end=400.0)
    for k in range(5):
        anim.show_frame(k)
        tr = res.trajectory(anim.times[k])
        assert np.allclose(anim.markers.get_offsets(), np.column_stack([tr.x[:, 0], tr.y[:, 0]]) / NMI, atol=1e-9)
    assert not np.allclose(tr.x[0, 0], u1.x + u1.velocity[0] * 400.0)  # it did leave its programme track


def test_circles_that_overlap_turn_red(fig7):
    # the programme (nobody manoeuvres): 0.42 mi apart at the closest approach, against 1 mi
    held = replace(fig7, manoeuvres=tuple(Manoeuvre(u.name, u.course_deg, u.speed, 0.0, 0.0, "none", math.inf, 0.0)
                                          for u in fig7.encounter.uavs))
    from deconflict_opt.analytic import closest_approach

    cpa = closest_approach(fig7.encounter.pair())
    anim = animation.animate(held, frames=3, end=2 * cpa.time)
    anim.show_frame(0)
    assert [c.get_edgecolor()[:3] for c in anim.circles] != [matplotlib.colors.to_rgb(animation.OVERLAP)] * 2
    anim.show_frame(1)
    assert [c.get_edgecolor()[:3] for c in anim.circles] == [matplotlib.colors.to_rgb(animation.OVERLAP)] * 2


def test_with_50_uavs_only_the_manoeuvring_are_named(tmp_path):
    from test_figures import many_uavs

    from deconflict_opt.summary import summarise

    res = solve(many_uavs(50))
    anim = animation.animate(res, frames=2)
    moving = summarise(res).manoeuvring
    assert 0 < len(moving) < LEGEND_MAX and sorted(anim.labels) == sorted(moving)
    assert len(anim.circles) == 50 and len(anim.markers.get_offsets()) == 50
    assert f"grey: {50 - len(moving)} UAVs holding" in " ".join(t.get_text() for t in anim._fig.axes[0].texts)
    anim.save(tmp_path / "a.gif", writer="pillow")


def test_bad_arguments_are_refused(fig7):
    with pytest.raises(InvalidTypeError, match="Resolution"):
        animation.animate(fig7.encounter)
    with pytest.raises(InvalidInputError, match="frames must be an integer >= 2, got 1"):
        animation.animate(fig7, frames=1)
    with pytest.raises(InvalidInputError, match="fps"):
        animation.animate(fig7, fps=0)
    with pytest.raises(InvalidInputError, match=r"frame must be in \[0, 1\], got 2"):
        animation.animate(fig7, frames=2).show_frame(2)
