"""A resolution as a moving picture, with matplotlib: ``deconflict solve FILE --animate out.gif``.

:func:`animate` returns a :class:`ResolutionAnimation` (a :class:`matplotlib.animation.FuncAnimation`)
of a :class:`~deconflict_opt.resolution.Resolution` flown: every UAV with its separation circle of radius
``d_min / 2`` (two circles touch when their UAVs are ``d_min`` apart; they turn red while they overlap),
the programme tracks (dotted), the flown tracks growing behind the UAVs, the keep-out zones and a clock.
It is built without pyplot, like the figures of :mod:`deconflict_opt.figures`, whose time span
(:func:`~deconflict_opt.figures.time_span`), trajectory sampling and labelling it shares: up to
:data:`~deconflict_opt.figures.LEGEND_MAX` UAVs each has its colour and name; beyond, only the UAVs that
manoeuvre do, those that hold are grey.

:func:`save_animation` writes one by the path's suffix (:data:`WRITERS`): ``.gif`` (Pillow, which comes
with matplotlib), ``.mp4`` (needs ``ffmpeg``) or ``.html`` (a self-contained JavaScript player, as
:func:`animation_html` returns it for a notebook: ``IPython.display.HTML(animation_html(res))``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from . import _checks
from .errors import InvalidInputError, InvalidTypeError
from .units import NMI

FRAMES = 100
"""Frames of an animation unless told (10 s at :data:`FPS`)."""
FPS = 10
"""Frames per second unless told."""
DPI = 80
"""Dots per inch of the frames unless told (of the 6.5 x 5.5 in figure)."""
TRACK_SAMPLES = 600
"""At least this many trajectory samples draw the flown tracks (the frames' times among them)."""
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg", ".html": "html"}
"""The animation formats, by suffix, and how each is written."""
OVERLAP = "#d62728"
"""Colour of a separation circle while it overlaps another (its UAV closer than ``d_min`` to another)."""
OVERLAP_RTOL = 1e-6
"""Circles overlap when their UAVs are closer than ``d_min (1 - OVERLAP_RTOL)``: an optimum lies on the
boundary, touching, and its rounding is no loss of separation."""


class ResolutionAnimation(FuncAnimation):
    """The animation :func:`animate` makes; a :class:`matplotlib.animation.FuncAnimation` with its parts
    named (for a notebook, or a test, to look at one frame).

    Attributes
    ----------
    resolution : Resolution
    times : numpy.ndarray
        The time (s) of every frame.
    markers : matplotlib.collections.PathCollection
        The UAVs' positions (mi, east and north), one offset per UAV in the encounter's order.
    circles : list of matplotlib.patches.Circle
        Each UAV's separation circle, radius ``d_min / 2``.
    tracks : list of matplotlib.lines.Line2D
        Each UAV's flown track up to the frame's time.
    labels : dict of str to matplotlib.text.Text
        The name beside each labelled UAV (all up to :data:`~deconflict_opt.figures.LEGEND_MAX` UAVs, else
        the manoeuvring ones).
    clock : matplotlib.text.Text
    """

    def __init__(self, resolution, figure: Figure, times: np.ndarray, fps: float, parts: dict) -> None:
        self.resolution = resolution
        self.times = times
        self.markers, self.circles, self.tracks = parts["markers"], parts["circles"], parts["tracks"]
        self.labels, self.clock = parts["labels"], parts["clock"]
        self._fine, self._stride, self._colours = parts["fine"], parts["stride"], parts["colours"]
        self._frames_per_second = fps
        super().__init__(figure, self.show_frame, frames=len(times), interval=1000.0 / fps, blit=False,
                         repeat=True)

    @property
    def fps(self) -> float:
        """Frames per second it is played at."""
        return self._frames_per_second

    def show_frame(self, k: int) -> list:
        """Draw frame ``k`` (the UAVs at ``times[k]``) on the figure; the artists changed."""
        if not 0 <= k < len(self.times):
            raise InvalidInputError(f"frame must be in [0, {len(self.times) - 1}], got {k!r}")
        tr = self._fine
        j = k * self._stride  # (the frames' times are every stride-th sample of the tracks')
        x, y = tr.x[:, j] / NMI, tr.y[:, j] / NMI
        self.markers.set_offsets(np.column_stack([x, y]))
        near = _overlapping(tr.x[:, j], tr.y[:, j], self.resolution.encounter.d_min)
        for i, circle in enumerate(self.circles):
            circle.center = (x[i], y[i])
            circle.set_edgecolor(OVERLAP if near[i] else self._colours[i])
            circle.set_linewidth(1.4 if near[i] else 0.7)
        for i, line in enumerate(self.tracks):
            line.set_data(tr.x[i, :j + 1] / NMI, tr.y[i, :j + 1] / NMI)
        r = self.resolution.encounter.d_min / 2 / NMI
        for name, text in self.labels.items():
            i = self.resolution.encounter.index(name)
            text.set_position((x[i] + 0.7 * r, y[i] + 0.7 * r))
        self.clock.set_text(clock_text(float(self.times[k])))
        self._draw_was_started = True  # (a frame drawn by hand is no animation forgotten: matplotlib's warning)
        return [self.markers, *self.circles, *self.tracks, *self.labels.values(), self.clock]


def clock_text(t: float) -> str:
    """The clock of a frame at ``t`` seconds: ``t = 75.0 s (1:15)``."""
    minutes, seconds = divmod(int(round(t)), 60)
    return f"t = {t:.1f} s ({minutes}:{seconds:02d})"


def _overlapping(x: np.ndarray, y: np.ndarray, d_min: float) -> np.ndarray:
    """Whether each UAV is closer than ``d_min`` to another (its circle overlaps another's)."""
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    np.fill_diagonal(d, np.inf)
    return (d < d_min * (1.0 - OVERLAP_RTOL)).any(axis=1)


def _resolution(res):
    from .resolution import Resolution

    if not isinstance(res, Resolution):
        raise InvalidTypeError(f"resolution must be a Resolution, got {res!r}")
    return res


def _count(field: str, value: object, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise InvalidInputError(f"{field} must be an integer >= {least}, got {value!r}")
    return int(value)


def animate(resolution, *, frames: int = FRAMES, fps: float = FPS, end: float | None = None,
            title: str | None = None, dpi: float = DPI) -> ResolutionAnimation:
    """The moving picture of a resolution flown.

    Parameters
    ----------
    resolution : Resolution
        What :func:`deconflict_opt.solve` returned.
    frames : int
        How many frames, at evenly spaced times from 0 to ``end`` (both included); at least 2.
    fps : float
        Frames per second it plays at (> 0).
    end : float, optional
        The last frame's time (s, > 0). Default :func:`deconflict_opt.figures.time_span`: 1.5 times the
        latest closest approach of the close pairs plus the time the last UAV is back on a straight track
        (the figures' time axis).
    title : str, optional
        The figure's title (default: the status and the smallest separation).
    dpi : float
        Dots per inch of the frames (the figure is 6.5 x 5.5 in: 520 x 440 pixels at the default).

    Returns
    -------
    ResolutionAnimation
        Save it with :func:`save_animation`, or ``.save()`` / ``.to_jshtml()`` as any matplotlib animation.
        (Matplotlib warns when an animation is deleted unrendered: render or save what you make.)

    Raises
    ------
    InvalidTypeError
        ``resolution`` is not a Resolution.
    InvalidInputError
        ``frames``, ``fps``, ``end`` or ``dpi`` out of range.
    """
    from .figures import _track_styles, time_span

    res = _resolution(resolution)
    frames = _count("frames", frames, 2)
    fps = _checks.positive("fps", fps)
    end = time_span(res) if end is None else _checks.positive("end", end)
    enc = res.encounter
    stride = max(1, math.ceil((TRACK_SAMPLES - 1) / (frames - 1)))
    fine_t = np.linspace(0.0, end, (frames - 1) * stride + 1)
    times = fine_t[::stride]
    fine = res.trajectory(fine_t)

    fig = Figure(figsize=(6.5, 5.5), dpi=_checks.positive("dpi", dpi), layout="constrained")
    ax = fig.add_subplot()
    styles = _track_styles(res)
    colours, circles, tracks, labels = [], [], [], {}
    r = enc.d_min / 2 / NMI
    for u, style in zip(enc.uavs, styles):
        grey = style["label"] == "_nolegend_"
        line = ax.plot([], [], **style)[0]
        colour = line.get_color()
        colours.append(colour)
        tracks.append(line)
        ex, ey = u.velocity
        ax.plot([u.x / NMI, (u.x + ex * end) / NMI], [u.y / NMI, (u.y + ey * end) / NMI], ":", color=colour, lw=0.8)
        circles.append(ax.add_patch(Circle((u.x / NMI, u.y / NMI), r, fill=False, lw=0.7, color=colour,
                                           alpha=0.5 if grey else 1.0)))
        if not grey:
            labels[u.name] = ax.text(u.x / NMI, u.y / NMI, u.name, fontsize=8, color=colour, clip_on=True)
    markers = ax.scatter(fine.x[:, 0] / NMI, fine.y[:, 0] / NMI, s=12, c=colours, zorder=5)
    for z in enc.zones:
        ax.add_patch(Circle((z.x / NMI, z.y / NMI), z.radius / NMI, color="grey", alpha=0.4))
    _fit(ax, fine, enc, end, r)
    holding = len(enc.uavs) - len(labels)
    ax.set(xlabel="east (mi)", ylabel="north (mi)", title=caption(res) if title is None else title)
    clock = ax.text(0.02, 0.98, clock_text(0.0), transform=ax.transAxes, va="top", family="monospace",
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"}, zorder=6)
    ax.text(0.98, 0.02, f"circles: d_min/2 = {enc.d_min / 2 / NMI:.3f} mi; dotted: programme"
            + (f"; grey: {holding} UAVs holding" if holding else ""), transform=ax.transAxes, ha="right",
            fontsize=7, color="0.3")
    parts = {"markers": markers, "circles": circles, "tracks": tracks, "labels": labels, "clock": clock,
             "fine": fine, "stride": stride, "colours": colours}
    anim = ResolutionAnimation(res, fig, times, fps, parts)
    anim.show_frame(0)
    fig.draw_without_rendering()  # the layout, once: then fixed (a third of each frame's drawing time)
    fig.set_layout_engine("none")
    return anim


def caption(res) -> str:
    """The default title of an animation: the status and the smallest separation (mi) of its pair."""
    from .summary import summarise

    closest = summarise(res).closest
    head = f"status {res.status.value}"
    if closest is None:
        return head
    return f"{head}; smallest separation {closest.distance / NMI:.3f} mi ({closest.first}-{closest.second})"


def _fit(ax, tr, enc, end: float, r: float) -> None:
    """Fixed limits, equal scales: the flown and programme tracks and the zones, a circle's margin around."""
    xs = [tr.x.ravel(), np.array([u.x + u.velocity[0] * end for u in enc.uavs])]
    ys = [tr.y.ravel(), np.array([u.y + u.velocity[1] * end for u in enc.uavs])]
    for z in enc.zones:
        xs.append(np.array([z.x - z.radius, z.x + z.radius]))
        ys.append(np.array([z.y - z.radius, z.y + z.radius]))
    x, y = np.concatenate(xs) / NMI, np.concatenate(ys) / NMI
    pad = 1.5 * r
    ax.set_xlim(x.min() - pad, x.max() + pad)
    ax.set_ylim(y.min() - pad, y.max() + pad)
    ax.set_aspect("equal", adjustable="box")  # (the limits stay: the axes' box takes the shape)


def check_target(path: str | os.PathLike, field: str = "path") -> Path:
    """The file an animation is to be written to, refused before anything is computed.

    Parameters
    ----------
    path : str or path
        Ending in one of :data:`WRITERS` (``.gif``, ``.mp4``, ``.html``).
    field : str
        What names it in errors (``--animate`` on the command line).

    Raises
    ------
    InvalidInputError
        An unknown suffix (naming it), a folder, a place that cannot be written, or ``.mp4`` without
        ``ffmpeg`` on the PATH.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidTypeError(f"{field} must be a str or path, got {path!r}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in WRITERS:
        raise InvalidInputError(f"{field} {str(path)!r}: unknown animation format {path.suffix or '(none)'!r}; "
                                f"expected one of {', '.join(WRITERS)}")
    if path.is_dir():
        raise InvalidInputError(f"{field} {str(path)!r} is a folder, not a file")
    if WRITERS[suffix] == "ffmpeg" and not FFMpegWriter.isAvailable():
        raise InvalidInputError(f"{field} {str(path)!r}: writing .mp4 needs ffmpeg, which is not on the PATH "
                                "(install it, or set matplotlib's rcParams['animation.ffmpeg_path']); "
                                "write a .gif or .html instead")
    _checks.writable_folder(f"{field} {str(path)!r}", path.parent)
    if path.exists() and not os.access(path, os.W_OK):
        raise InvalidInputError(f"{field} {str(path)!r}: cannot write the file: it is read-only")
    return path


def animation_html(resolution, **kwargs) -> str:
    """The animation as a self-contained HTML JavaScript player (its frames embedded as PNGs), for a
    notebook (``IPython.display.HTML(animation_html(res))``) or a web page; ``kwargs`` as :func:`animate`'s."""
    anim = animate(resolution, **kwargs)
    return anim.to_jshtml(fps=anim.fps, default_mode="once")


def save_animation(resolution, path: str | os.PathLike, **kwargs) -> Path:
    """Write the animation of a resolution to ``path``, in the format its suffix names (:data:`WRITERS`).

    Parameters
    ----------
    resolution : Resolution
    path : str or path
        ``.gif`` (Pillow), ``.mp4`` (ffmpeg) or ``.html`` (:func:`animation_html`).
    **kwargs
        As :func:`animate`'s (``frames``, ``fps``, ``end``, ``title``, ``dpi``).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidInputError
        As :func:`check_target` (checked before anything is drawn), or :func:`animate`'s arguments.
    """
    path = check_target(path)
    kind = WRITERS[path.suffix.lower()]
    if kind == "html":
        path.write_text(animation_html(resolution, **kwargs), encoding="utf-8")
        return path
    anim = animate(resolution, **kwargs)
    writer = PillowWriter(fps=anim.fps) if kind == "pillow" else FFMpegWriter(fps=anim.fps)
    anim.save(path, writer=writer)
    return path
