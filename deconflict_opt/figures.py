"""The paper's figures and the optimiser's, with matplotlib.

Every ``*_figure`` function returns a :class:`matplotlib.figure.Figure` built without pyplot (no
global state, no display needed: safe under the Agg backend and in worker processes); save it with
``fig.savefig(path)``. The ``draw_*`` functions draw one panel on a given axes, for composing.
Plots use the paper's units: nautical miles (labelled "mi", as the paper does) and knots.

* :func:`dangerous_courses_figure` — area ``S_D`` of dangerous courses, one panel per pair
  (the paper's ``V1 < V2``, ``V1 = V2``, ``V1 > V2``, Figs 3-6);
* :func:`figure7` — ``S_D`` with the initial point, our nearest safe point and the paper's (Fig. 7);
* :func:`dangerous_speeds_figure` — the wedge of dangerous speeds and the nearest safe speeds (Fig. 8);
* :func:`braking_figure` — speed and distance against time under active and passive braking;
* :func:`omega_kv_figure` — ``Ω_KV``, dangerous (course of 1, speed of 2), and its nearest safe point (Fig. 10);
* :func:`bands_figure` — course and speed conflict bands of every UAV of an encounter;
* :func:`areas_figure` — the four panels above for one pair (``deconflict areas``);
* :func:`trajectories_figure`, :func:`separation_figure`, :func:`resolution_figure` — a resolution
  flown, with the separation circles at each pair's closest approach, and separation against time
  (over :func:`time_span`, which :mod:`deconflict_opt.animation` shows too).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from . import _checks
from .angles import arc_intervals
from .encounter import Encounter, Pair
from .errors import InvalidInputError, InvalidTypeError
from .status import Status
from .units import KNOT, NMI
from .vehicle import Braking

DANGER = "#d62728"
"""Colour of dangerous areas and bands."""
GRID = 361
"""Samples per axis of the membership grids (1° in course)."""
PAPER_FIG7_COURSES_DEG = (63.0, 323.0)
"""The paper's 'optimal' courses of Figure 7 (safe but not the nearest safe point: an erratum)."""


FORMATS = tuple(sorted(FigureCanvasBase.get_supported_filetypes()))
"""The file formats a figure can be saved in, by suffix (``png``, ``svg``, ``pdf``, ...)."""


@dataclass(frozen=True)
class FigureTarget:
    """Where a command writes its figures (``deconflict solve --plot``, ``deconflict areas --plot``).

    A path with a suffix is one file, in the format the suffix names (:data:`FORMATS`); a command that
    draws figures of several kinds writes the others beside it, the kind added to its stem
    (``a.svg``, ``a_bands.svg``). A path without a suffix, or an existing folder, is a folder of PNGs
    named ``STEM_KIND.png``. Make it with :meth:`check`, which refuses a target that cannot be written
    before anything is computed.

    Attributes
    ----------
    path : Path
    folder : bool
        Whether ``path`` is a folder.
    """

    path: Path
    folder: bool

    @classmethod
    def check(cls, field: str, path: str | os.PathLike) -> FigureTarget:
        """The target ``path`` names, its folder made and proved writable; ``field`` names it in errors.

        Raises
        ------
        InvalidInputError
            An unknown format, or a place that cannot be written (naming ``field`` and the path).
        """
        if not isinstance(path, (str, os.PathLike)):
            raise InvalidTypeError(f"{field} must be a str or path, got {path!r}")
        path = Path(path)
        if path.is_dir() or not path.suffix:
            return cls(_checks.writable_folder(field, path), folder=True)
        if path.suffix[1:].lower() not in FORMATS:
            raise InvalidInputError(f"{field} {str(path)!r}: unknown figure format {path.suffix!r}; "
                                    f"expected one of {', '.join(FORMATS)}")
        _checks.writable_folder(f"{field} {str(path)!r}", path.parent)
        if path.exists() and not os.access(path, os.W_OK):
            raise InvalidInputError(f"{field} {str(path)!r}: cannot write the file: it is read-only")
        return cls(path, folder=False)

    def main(self, stem: str, kind: str) -> Path:
        """The path of the command's main figure: the file itself, or ``STEM_KIND.png`` in the folder."""
        return self.path / f"{stem}_{kind}.png" if self.folder else self.path

    def beside(self, stem: str, kind: str) -> Path:
        """The path of a figure of another kind: ``STEM_KIND.png`` in the folder, or beside the file with
        the kind added to its stem (and its format)."""
        if self.folder:
            return self.path / f"{stem}_{kind}.png"
        return self.path.with_name(f"{self.path.stem}_{kind}{self.path.suffix}")


def _pair(pair: object) -> Pair:
    if not isinstance(pair, Pair):
        raise InvalidTypeError(f"pair must be a Pair, got {pair!r}")
    return pair


def _figure(ncols: int = 1, nrows: int = 1, width: float = 5.5, height: float = 4.5):
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, list(axes.ravel())


def _shade(ax, x, y, mask, label: str) -> None:
    """Fill the grid cells where ``mask`` holds (the dangerous area)."""
    ax.contourf(x, y, mask.astype(float), levels=[0.5, 1.5], colors=[DANGER], alpha=0.35)
    ax.plot([], [], color=DANGER, alpha=0.35, lw=8, label=label)  # contourf has no legend entry


def _point(ax, x, y, label: str, marker: str, color: str) -> None:
    ax.plot([x], [y], marker, color=color, ms=8, label=label, zorder=5)


# ------------------------------------------------------------ the paper's areas

def draw_dangerous_courses(ax, pair: Pair, title: str | None = None) -> None:
    """``S_D`` in the (K1, K2) plane with its boundary curves and the initial point."""
    from .analytic import course_area_boundary, dangerous_courses

    k = np.linspace(0.0, 360.0, GRID)
    k1, k2 = np.meshgrid(k, k, indexing="xy")
    _shade(ax, k1, k2, dangerous_courses(pair, k1, k2), "dangerous courses S_D")
    for c in course_area_boundary(pair):
        ax.plot(c.x, c.y, color="k", lw=0.8, ls="-" if c.side == 1 else "--")
    _point(ax, pair.course1_deg, pair.course2_deg, "initial", "o", "k")
    ax.set(xlim=(0, 360), ylim=(0, 360), xlabel="K1 (deg)", ylabel="K2 (deg)", xticks=range(0, 361, 60),
           yticks=range(0, 361, 60), title=title or f"V1 = {pair.speed1 / KNOT:.1f} kn, V2 = {pair.speed2 / KNOT:.1f} kn")


def dangerous_courses_figure(pairs: Mapping[str, Pair]) -> Figure:
    """One ``S_D`` panel per pair, titled by its key (e.g. ``V1 < V2``)."""
    if not isinstance(pairs, Mapping) or not pairs:
        raise InvalidTypeError(f"pairs must be a non-empty mapping of title to Pair, got {pairs!r}")
    fig, axes = _figure(len(pairs))
    for ax, (title, pair) in zip(axes, pairs.items()):
        draw_dangerous_courses(ax, _pair(pair), title)
    axes[0].legend(loc="upper right", fontsize=8)
    return fig


def figure7(pair: Pair, paper_courses_deg: tuple[float, float] | None = PAPER_FIG7_COURSES_DEG) -> Figure:
    """``S_D`` with the initial point, the nearest safe point (ours) and the paper's choice."""
    from .analytic import nearest_safe_courses

    pair = _pair(pair)
    fig, (ax,) = _figure(width=6.5, height=6.0)
    draw_dangerous_courses(ax, pair, "dangerous courses and the nearest safe point")
    best = nearest_safe_courses(pair)
    if best.status is Status.OPTIMAL:
        _point(ax, best.course1_deg, best.course2_deg,
               f"nearest safe ({best.course1_deg:.2f}°, {best.course2_deg:.2f}°)", "*", "tab:green")
    if paper_courses_deg is not None:
        _point(ax, *paper_courses_deg, f"paper ({paper_courses_deg[0]:g}°, {paper_courses_deg[1]:g}°)", "s", "tab:blue")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def draw_dangerous_speeds(ax, pair: Pair) -> None:
    """The dangerous (V1, V2) wedge, its lines ``V1 = k V2``, the initial and the nearest safe speeds."""
    from .analytic import dangerous_speeds, nearest_safe_speeds, speed_area

    top = 1.3 * max(pair.speed1, pair.speed2)
    v = np.linspace(0.0, top, GRID)
    v1, v2 = np.meshgrid(v, v, indexing="xy")
    _shade(ax, v1 / KNOT, v2 / KNOT, dangerous_speeds(pair, v1, v2), "dangerous speeds")
    for side, k in speed_area(pair).k.items():
        if math.isfinite(k) and k > 0.0:
            ax.plot(v / KNOT, v / k / KNOT, "k-" if side == 1 else "k--", lw=0.8, label=f"V1 = {k:.3f} V2")
    _point(ax, pair.speed1 / KNOT, pair.speed2 / KNOT, "initial", "o", "k")
    best = nearest_safe_speeds(pair)
    if best.status is Status.OPTIMAL:
        _point(ax, best.speed1 / KNOT, best.speed2 / KNOT,
               f"nearest safe ({best.speed1 / KNOT:.2f}, {best.speed2 / KNOT:.2f} kn)", "*", "tab:green")
    ax.set(xlim=(0, top / KNOT), ylim=(0, top / KNOT), xlabel="V1 (kn)", ylabel="V2 (kn)",
           title=f"dangerous speeds, K1 = {pair.course1_deg:.0f}°, K2 = {pair.course2_deg:.0f}°")
    ax.legend(loc="upper left", fontsize=8)


def dangerous_speeds_figure(pair: Pair) -> Figure:
    """The dangerous speeds of a pair at its courses, with the nearest safe speeds (Fig. 8)."""
    fig, (ax,) = _figure(width=6.0, height=5.5)
    draw_dangerous_speeds(ax, _pair(pair))
    return fig


def draw_omega_kv(ax, pair: Pair, speed_per_degree: float) -> None:
    """``Ω_KV`` in the (K1, V2) plane, its boundaries ``G_1KV``/``G_2KV`` and its nearest safe point."""
    from .analytic import course_speed_boundary, dangerous_course_speed, nearest_safe_course_speed

    top = 2.0 * max(pair.speed1, pair.speed2)
    k1, v2 = np.meshgrid(np.linspace(0.0, 360.0, GRID), np.linspace(0.0, top, GRID), indexing="xy")
    _shade(ax, k1, v2 / KNOT, dangerous_course_speed(pair, k1, v2), "Ω_KV")
    for c in course_speed_boundary(pair, max_speed2=top):
        ax.plot(c.x, c.y / KNOT, "k-" if c.side == 1 else "k--", lw=0.8)
    _point(ax, pair.course1_deg, pair.speed2 / KNOT, "initial", "o", "k")
    best = nearest_safe_course_speed(pair, speed_per_degree)
    if best.status is Status.OPTIMAL:
        _point(ax, best.course1_deg, best.speed2 / KNOT,
               f"nearest safe ({best.course1_deg:.2f}°, {best.speed2 / KNOT:.2f} kn)", "*", "tab:green")
    ax.set(xlim=(0, 360), ylim=(0, top / KNOT), xlabel="K1 (deg)", ylabel="V2 (kn)", xticks=range(0, 361, 60),
           title=f"Ω_KV (metric {speed_per_degree / KNOT:.2f} kn per degree)")
    ax.legend(loc="upper right", fontsize=8)


def omega_kv_figure(pair: Pair, speed_per_degree: float = 0.1 * KNOT) -> Figure:
    """``Ω_KV`` of a pair and its nearest safe point under the metric ``speed_per_degree`` (m/s per degree)."""
    fig, (ax,) = _figure(width=6.5, height=5.0)
    draw_omega_kv(ax, _pair(pair), speed_per_degree)
    return fig


def braking_figure(braking: Braking, v0: float, v_target: float) -> Figure:
    """Speed and distance travelled against time, active and passive braking from ``v0`` to ``v_target``."""
    from .braking import profile

    if not isinstance(braking, Braking):
        raise InvalidTypeError(f"braking must be a Braking, got {braking!r}")
    laws = {mode: profile(v0, v_target, braking, mode) for mode in ("active", "passive")}
    end = 1.3 * max(p.duration for p in laws.values())
    t = np.linspace(0.0, end, 600)
    fig, (av, ad) = _figure(2, width=5.0, height=4.0)
    for mode, p in laws.items():
        line = av.plot(t, p.speed(t) / KNOT, label=f"{mode}: τ = {p.duration:.1f} s, S = {p.distance:.0f} m")[0]
        ad.plot(t, p.position(t), color=line.get_color(), label=mode)
        av.axvline(p.duration, color=line.get_color(), ls=":", lw=0.8)
    av.axhline(v_target / KNOT, color="k", ls="--", lw=0.8)
    av.set(xlabel="time (s)", ylabel="speed (kn)", title=f"braking {v0 / KNOT:.1f} → {v_target / KNOT:.1f} kn")
    ad.set(xlabel="time (s)", ylabel="distance (m)", title="distance travelled")
    av.legend(fontsize=8)
    ad.legend(fontsize=8)
    return fig


# ------------------------------------------------------------ bands

def _encounter_bands(encounter: Encounter, i: int):
    """Course arcs and speed intervals of UAV ``i`` dangerous against any other UAV (the others holding)."""
    from .analytic import course_bands, speed_bands

    arcs, speeds = [], []
    for j in range(len(encounter.uavs)):
        if j != i:
            pair = encounter.pair(i, j)
            arcs += course_bands(pair, 1)
            speeds += speed_bands(pair, 1)
    return arcs, speeds


def _arc_spans(arcs) -> list[tuple[float, float]]:
    """``(start, width)`` spans of an arc set on the [0, 360] axis (an arc through north, ``lo > hi``
    as :mod:`deconflict_opt.angles` writes it, is split in two)."""
    return [(lo, hi - lo) for lo, hi in arc_intervals(arcs)]


def draw_bands(ax_course, ax_speed, encounter: Encounter) -> None:
    """One row per UAV: dangerous courses (left axes) and speeds (right axes), with the programme marked."""
    names = [u.name for u in encounter.uavs]
    top = 1.3 * max(u.speed for u in encounter.uavs)
    for row, u in enumerate(encounter.uavs):
        arcs, speeds = _encounter_bands(encounter, row)
        ax_course.broken_barh(_arc_spans(arcs), (row - 0.35, 0.7), color=DANGER, alpha=0.6)
        ax_speed.broken_barh([(lo / KNOT, (min(hi, top) - lo) / KNOT) for lo, hi in speeds], (row - 0.35, 0.7),
                             color=DANGER, alpha=0.6)
        ax_course.plot([u.course_deg], [row], "ko")
        ax_speed.plot([u.speed / KNOT], [row], "ko")
    for ax in (ax_course, ax_speed):
        ax.set_yticks(range(len(names)), names, fontsize=8 if len(names) > 20 else None)
        ax.set_ylim(-0.6, len(names) - 0.4)
    ax_course.set(xlim=(0, 360), xticks=range(0, 361, 45), xlabel="course (deg)", title="course bands")
    ax_speed.set(xlim=(0, top / KNOT), xlabel="speed (kn)", title="speed bands")


def bands_figure(encounter: Encounter) -> Figure:
    """Conflict bands (DAIDALUS-style) of every UAV: its courses and speeds that lose separation
    with some other UAV while all others hold; the dot is the programme."""
    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    # rows of 0.6 in up to 20 UAVs, then 12 in in all (50 UAVs: 0.24 in, for 8-point names), at least 0.2 in
    row = max(0.2, min(0.6, 12.0 / len(encounter.uavs)))
    fig, (ac, asp) = _figure(2, width=5.5, height=1.2 + row * len(encounter.uavs))
    draw_bands(ac, asp, encounter)
    return fig


def areas_figure(pair: Pair, speed_per_degree: float = 0.1 * KNOT, names: tuple[str, str] = ("UAV1", "UAV2")
                 ) -> Figure:
    """The dangerous areas of one pair (courses, speeds, Ω_KV) and both UAVs' bands."""
    from .vehicle import Vehicle

    pair = _pair(pair)
    fig, axes = _figure(2, 3, width=6.0, height=4.6)
    draw_dangerous_courses(axes[0], pair, "dangerous courses S_D")
    axes[0].legend(loc="upper right", fontsize=8)
    draw_dangerous_speeds(axes[1], pair)
    draw_omega_kv(axes[2], pair, speed_per_degree)
    draw_bands(axes[4], axes[5], Encounter.from_pair(pair, Vehicle.ideal(), names))
    axes[3].axis("off")
    axes[3].text(0.0, 0.5, f"{names[0]} → {names[1]}: bearing {pair.bearing_deg:.1f}°, "
                 f"distance {pair.distance / NMI:.3f} mi\n"
                 f"courses {pair.course1_deg:.1f}° / {pair.course2_deg:.1f}°, "
                 f"speeds {pair.speed1 / KNOT:.2f} / {pair.speed2 / KNOT:.2f} kn\n"
                 f"permitted distance {pair.d_min / NMI:.3f} mi", va="center", fontsize=10)
    return fig


# ------------------------------------------------------------ resolutions

LEGEND_MAX = 12
"""Most entries a legend shows; the rest are counted in its last entry."""
HOLDING = "0.6"
"""Colour of the tracks of UAVs that hold, when there are too many UAVs for a legend of them all."""


def _legend(ax, **kwargs) -> None:
    """The axes' legend, cut to :data:`LEGEND_MAX` entries (the last saying how many more there are)."""
    handles, labels = ax.get_legend_handles_labels()
    if len(handles) > LEGEND_MAX:
        more = len(handles) - LEGEND_MAX + 1
        handles = handles[:LEGEND_MAX - 1] + [ax.plot([], [], " ")[0]]
        labels = labels[:LEGEND_MAX - 1] + [f"... and {more} more"]
    ax.legend(handles, labels, **kwargs)


def _close(res) -> tuple:
    """The pairs of a resolution that come within :data:`~deconflict_opt.summary.CLOSE_FACTOR` d_min."""
    from .summary import close_pairs

    return close_pairs(res.separations, res.encounter.d_min)


def time_span(res) -> float:
    """The end (s) of the time a resolution's figures and animations show, from 0.

    1.5 times the latest closest approach of the pairs that come within
    :data:`~deconflict_opt.summary.CLOSE_FACTOR` ``d_min`` (of every pair when none does: a pair of nearly
    equal velocities far apart has its closest approach hours away), plus the
    :attr:`~deconflict_opt.resolution.Resolution.horizon` after which every UAV flies straight (the end of
    the dynamic model's return legs; 0 for instantaneous manoeuvres); at least 1 s.
    """
    end = max((s.time for s in _close(res) or res.separations), default=0.0) * 1.5 + res.horizon
    return max(end, 1.0)


def _times(res, samples: int = 1500) -> np.ndarray:
    """``samples`` times evenly over ``[0, time_span(res)]``."""
    return np.linspace(0.0, time_span(res), samples)


def _track_styles(res) -> list[dict]:
    """The line style of every UAV's track: up to :data:`LEGEND_MAX` UAVs each its own colour (matplotlib's
    cycle, left to the axes: ``color`` absent) and label; beyond, the UAVs that hold are grey and unlabelled
    (``label`` ``"_nolegend_"``), only the manoeuvring ones keep theirs."""
    from .summary import summarise

    moving = set(summarise(res).manoeuvring)
    crowd = len(res.encounter.uavs) > LEGEND_MAX
    return [{"color": HOLDING, "lw": 0.6, "label": "_nolegend_"} if crowd and u.name not in moving
            else {"label": u.name} for u in res.encounter.uavs]


def draw_trajectories(ax, res, t: np.ndarray | None = None) -> None:
    """Flown tracks (solid), programme tracks (dotted), and the ``d_min`` circle around the first UAV of
    every pair that comes within :data:`~deconflict_opt.summary.CLOSE_FACTOR` ``d_min`` at its closest
    approach. Up to :data:`LEGEND_MAX` UAVs each has its colour and legend entry; beyond, only the UAVs
    that manoeuvre do, those that hold are grey under one entry."""
    enc = res.encounter
    t = _times(res) if t is None else t
    tr = res.trajectory(t)
    styles = _track_styles(res)
    for i, (u, style) in enumerate(zip(enc.uavs, styles)):
        grey = style["label"] == "_nolegend_"
        line = ax.plot(tr.x[i] / NMI, tr.y[i] / NMI, **style)[0]
        ex, ey = u.velocity
        ax.plot([u.x / NMI, (u.x + ex * t[-1]) / NMI], [u.y / NMI, (u.y + ey * t[-1]) / NMI], ":",
                color=line.get_color(), lw=0.8)
        ax.plot([u.x / NMI], [u.y / NMI], "o", color=line.get_color(), ms=4 if not grey else 2)
    holding = sum(style["label"] == "_nolegend_" for style in styles)
    if holding:
        ax.plot([], [], color=HOLDING, lw=0.6, label=f"holding ({holding} UAVs)")
    for s in _close(res):
        at = res.trajectory(s.time)
        a, b = enc.index(s.first), enc.index(s.second)
        ax.add_patch(Circle((at.x[a, 0] / NMI, at.y[a, 0] / NMI), enc.d_min / NMI, fill=False, ls="--", lw=0.7))
        ax.plot([at.x[a, 0] / NMI, at.x[b, 0] / NMI], [at.y[a, 0] / NMI, at.y[b, 0] / NMI], "k-", lw=0.5)
    for z in enc.zones:
        ax.add_patch(Circle((z.x / NMI, z.y / NMI), z.radius / NMI, color="grey", alpha=0.4))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="east (mi)", ylabel="north (mi)", title="flown (solid) and programme (dotted)")
    _legend(ax, fontsize=8, loc="upper left")


def draw_separations(ax, res, t: np.ndarray | None = None) -> None:
    """Distance against time of the pairs that come within :data:`~deconflict_opt.summary.CLOSE_FACTOR`
    ``d_min`` (the others stay above the plot's interest), and the permitted distance."""
    from .summary import CLOSE_FACTOR

    enc = res.encounter
    t = _times(res) if t is None else t
    tr = res.trajectory(t)
    close = _close(res)
    for s in close:
        a, b = enc.index(s.first), enc.index(s.second)
        ax.plot(t, np.hypot(tr.x[b] - tr.x[a], tr.y[b] - tr.y[a]) / NMI, lw=0.8, label=f"{s.first}-{s.second}")
    ax.axhline(enc.d_min / NMI, color="k", ls="--", lw=0.8, label="permitted")
    ax.set_ylim(0, 4 * enc.d_min / NMI)
    ax.set(xlabel="time (s)", ylabel="separation (mi)",
           title=f"pairs within {CLOSE_FACTOR:g} d_min ({len(close)} of {len(res.separations)})")
    _legend(ax, fontsize=7, ncol=2, loc="upper right")


def trajectories_figure(res) -> Figure:
    """The tracks of a :class:`~deconflict_opt.resolution.Resolution`, with the separation circles."""
    fig, (ax,) = _figure(width=6.5, height=5.5)
    draw_trajectories(ax, res)
    return fig


def separation_figure(res) -> Figure:
    """The separation of every pair of a resolution against time."""
    fig, (ax,) = _figure(width=6.5, height=4.5)
    draw_separations(ax, res)
    return fig


def resolution_figure(res) -> Figure:
    """Trajectories with separation circles beside separation against time."""
    fig, (ax, bx) = _figure(2, width=6.0, height=5.0)
    t = _times(res)
    draw_trajectories(ax, res, t)
    draw_separations(bx, res, t)
    return fig
