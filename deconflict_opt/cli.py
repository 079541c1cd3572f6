"""Command line of deconflict_opt.

``deconflict solve FILE.toml`` resolves an encounter file (:mod:`deconflict_opt.scenario`) and prints
the manoeuvre of every UAV, the separation of every pair and the status (``--json`` for machines,
``--plot`` for figures, latitudes and longitudes when the file gives geography); ``deconflict solve
FILE.scn --d-min 50`` reads a BlueSky scenario instead, and ``--export-scn OUT.scn`` writes the
resolution as one (:mod:`deconflict_opt.bluesky`); ``--animate OUT.gif`` (``.mp4``, ``.html``) writes the
resolution as a moving picture (:mod:`deconflict_opt.animation`); ``deconflict areas FILE.toml --plot FILE``
draws the dangerous areas and bands;
``deconflict study FILE.toml --out DIR`` a sensitivity study; ``deconflict example fig7`` the analytic
report of one of the paper's encounters. (The validation campaigns are the repository's, not the
installed package's: ``make validate``.)

A ``--plot`` path with a suffix is a file in that format (``.png``, ``.svg``, ``.pdf``, ...), any figure
of another kind written beside it with the kind added to its stem; a path without one is a folder of
PNGs (:class:`deconflict_opt.figures.FigureTarget`). It is checked before anything is solved, as the
``--animate`` and ``--export-scn`` paths are.

Exit codes: 0 solved (or nothing to do) and verified, 1 no verified manoeuvre, 2 bad input (the message,
``deconflict COMMAND: error: ...``, names the file, the field and the value), 141 when the reader of
the output stopped reading (``| head``; quietly).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

from .encounter import Pair
from .errors import DeconflictError, InvalidInputError
from .geography import EastNorth, GeoPoint, LocalFrame
from .status import Status
from .summary import CLOSE_FACTOR
from .units import KNOT, NMI

EXIT_CUT_SHORT = 3
"""Exit code of a solve its ``--time-limit`` cut short with a manoeuvre (the best found so far, verified)."""
EXIT_INTERRUPTED = 130
"""Exit code of a run Ctrl-C ended (128 + SIGINT, as a shell reports it); a solve prints its best so far."""
PROGRESS_AFTER = 1.0
"""Seconds of solving after which progress is reported on standard error, then at most once a second."""
EXIT_BROKEN_PIPE = 141
"""Exit code when the reader of standard output stopped reading (``| head``): 128 + SIGPIPE, as a
shell reports a program that the signal ended."""

JSON_SCHEMA_VERSION = 1
"""Version of the ``solve --json`` schema (docs/json_format.md): raised when a field changes meaning or
goes; new fields do not raise it."""

EXAMPLES = {
    "fig7": ("Figure 7: α = 90°, D = 3 mi, d_d = 1 mi, K1 = 45°, V1 = 15 kn, K2 = 315°, V2 = 20 kn",
             Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)),
    "fig8": ("Figure 8: α = 45°, D = 3 mi, d_d = 1 mi, K1 = 90°, V1 = 18 kn, K2 = 180°, V2 = 21 kn",
             Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI)),
    "fig9": ("Figure 9: as Figure 8 with V1 = 17 kn, V2 = 22 kn",
             Pair(45, 3 * NMI, 90, 17 * KNOT, 180, 22 * KNOT, NMI)),
}


def _arcs(arcs) -> str:
    return ", ".join(f"[{lo:.2f}°, {hi:.2f}°]" for lo, hi in arcs) or "none"


def _intervals(bands) -> str:
    return ", ".join(f"[{lo / KNOT:.2f}, {hi / KNOT:.2f}] kn" for lo, hi in bands) or "none"


def describe(pair: Pair, speed_per_degree: float = 0.1 * KNOT) -> str:
    """A readable report of the analytic resolution of a pair (miles and knots)."""
    from .analytic import (closest_approach, course_bands, nearest_safe_course_speed, nearest_safe_courses,
                           nearest_safe_speeds, speed_bands)

    cpa = closest_approach(pair)
    lines = [f"closest approach {cpa.distance / NMI:.3f} mi in {cpa.time:.1f} s "
             f"(permitted {pair.d_min / NMI:.3f} mi)", "",
             "conflict bands (the other UAV holding):",
             f"  UAV 1 courses {_arcs(course_bands(pair, 1))}   speeds {_intervals(speed_bands(pair, 1))}",
             f"  UAV 2 courses {_arcs(course_bands(pair, 2))}   speeds {_intervals(speed_bands(pair, 2))}", "",
             f"{'manoeuvre':<24}{'status':<14}{'UAV 1':<22}{'UAV 2':<22}{'D_min':>10}{'cost':>12}"]
    c = nearest_safe_courses(pair)
    s = nearest_safe_speeds(pair)
    k = nearest_safe_course_speed(pair, speed_per_degree)
    rows = [("courses", c, f"K1 {c.course1_deg:7.2f}°", f"K2 {c.course2_deg:7.2f}°", f"{c.cost:.2f}°"),
            ("speeds (braking)", s, f"V1 {s.speed1 / KNOT:6.2f} kn", f"V2 {s.speed2 / KNOT:6.2f} kn",
             f"{s.cost / KNOT:.2f} kn"),
            ("course 1 + speed 2", k, f"K1 {k.course1_deg:7.2f}°", f"V2 {k.speed2 / KNOT:6.2f} kn",
             f"{k.cost:.2f}°")]
    for name, r, one, two, cost in rows:
        lines.append(f"{name:<24}{r.status.value:<14}{one:<22}{two:<22}{r.d_cpa / NMI:>7.3f} mi{cost:>12}")
        if r.reason:
            lines.append(f"{'':<24}{r.reason}")
    lines.append(f"\ncourse-speed metric: {speed_per_degree / KNOT:.2f} kn per degree")
    return "\n".join(lines)


def _deg(course_deg: float) -> str:
    """A course to 0.01°, in [0, 360): 359.999999° (a solver's north) prints as 0.00, not 360.00."""
    return f"{round(course_deg, 2) % 360.0:.2f}"


def _title(scenario) -> str:
    return f"{scenario.name}: {scenario.description}" if scenario.description else scenario.name


def _status(status, reason: str) -> str:
    return f"status {status.value}" + (f": {reason}" if reason else "")


def _summary_lines(summary) -> list[str]:
    """The smallest separation and the UAVs that manoeuvre (the status and objective are the method's)."""
    lines = []
    if summary.closest is not None:
        c = summary.closest
        lines.append(f"smallest separation {c.distance / NMI:.6f} mi: {c.first}-{c.second} at {c.time:.1f} s "
                     f"(permitted {summary.d_min / NMI:.3f} mi)")
    lines.append(f"manoeuvring: {', '.join(summary.manoeuvring) or 'none'} "
                 f"({len(summary.manoeuvring)} of {summary.uavs} UAVs)")
    return lines


def _close_heading(summary, what: str) -> str:
    """Which pairs are listed, out of how many, and where the rest are."""
    listed = f"{len(summary.close)} of {summary.pairs}" if summary.close else f"none of {summary.pairs}"
    return (f"{what} within {summary.factor:g} d_min ({summary.factor * summary.d_min / NMI:.3f} mi): {listed}; "
            "every pair in --json")


def _close_zones(clearances, radius, factor: float) -> list:
    """The zone clearances within ``factor`` times the zone's radius."""
    return [z for z in clearances if z.distance < factor * radius[z.second]]


def _solve_report(scenario, res, check, factor: float) -> str:
    """The summary first (status, objective and its unit, smallest separation, who manoeuvres), then the
    manoeuvre of every UAV and the separation of the pairs that come within ``factor`` d_min."""
    from .summary import objective_terms, summarise

    summary = summarise(res, factor)
    lines = [_title(scenario), "", _status(res.status, res.reason),
             f"verified by independent simulation: {'yes' if check.ok else 'NO'}"
             + (f" ({'; '.join(check.violations)})" if check.violations else ""),
             f"objective {res.objective:.6g} = {objective_terms(scenario.weights, res.dynamic)}",
             *_summary_lines(summary),
             f"method {res.stats.method}, {res.stats.starts} starts, solve {res.stats.solve_time:.3f} s "
             f"(+ build {res.stats.build_time:.3f} s)", *_coverage_lines(res.coverage),
             "", *_manoeuvre_table(scenario.encounter, res), *_positions_table(scenario.frame, _key_points(res)),
             "", _close_heading(summary, "pairs")]
    return "\n".join(lines + _separation_table(res, check, summary))


def _coverage_lines(coverage) -> list[str]:
    """What the search covered of the dynamic model's discrete choices (none for the instantaneous model)."""
    if coverage is None:
        return []
    what = "combinations of passing sides, turn directions and speed laws"
    if coverage.every_one_solved:
        return [f"discrete choices: every one of the {coverage.combinations} {what} solved"]
    return [f"discrete choices: {coverage.combinations} {what}, not each solved (the best of those the "
            "search reached)"]


def _manoeuvre_table(enc, res) -> list[str]:
    """One row per UAV: course, speed, onsets, braking, return, time loss and offset."""
    lines = [f"{'UAV':<8}{'course (deg)':>26}{'speed (kn)':>18}{'turn at':>9}{'brake at':>9}{'braking':>9}"
             f"{'return at':>11}{'time loss':>11}{'offset':>10}"]
    for u, m in zip(enc.uavs, res.manoeuvres):
        # ("z": a value that rounds to zero prints unsigned, as a plan's -3e-29 m offset of a UAV that does not turn)
        course = f"{_deg(u.course_deg)} → {_deg(m.course_deg)} ({m.course_change_deg:+z.2f})"
        speed = f"{u.speed / KNOT:.2f} → {m.speed / KNOT:.2f}"
        ret = "-" if math.isinf(m.return_time) else f"{m.return_time:z.1f} s"
        lines.append(f"{u.name:<8}{course:>26}{speed:>18}{m.turn_onset:>z7.1f} s{m.brake_onset:>z7.1f} s"
                     f"{m.braking:>9}{ret:>11}{res.time_loss.get(u.name, 0.0):>z9.2f} s"
                     f"{res.offset.get(u.name, 0.0):>z8.1f} m")
    return lines


def _separation_table(res, check, summary) -> list[str]:
    """The close pairs, planned and flown, and the zones approached within the same factor of their radius."""
    enc = res.encounter
    radius = {z.name: z.radius for z in enc.zones}
    zones = _close_zones(res.zone_clearances, radius, summary.factor)
    if not summary.close and not zones:
        return []
    flown = {(s.first, s.second): s for s in check.separations}
    lines = [f"{'pair':<16}{'planned min (mi)':>17}{'at (s)':>9}{'flown min (mi)':>16}{'permitted':>11}"]
    for s in summary.close:
        f = flown.get((s.first, s.second))
        lines.append(f"{s.first + '-' + s.second:<16}{s.distance / NMI:>17.6f}{s.time:>9.1f}"
                     f"{(f.distance / NMI if f else math.nan):>16.6f}{enc.d_min / NMI:>9.3f} mi")
    for z in zones:  # distance to the zone's centre against its radius
        lines.append(f"{z.first + '-' + z.second:<16}{z.distance / NMI:>17.6f}{z.time:>9.1f}{'(zone centre)':>16}"
                     f"{radius[z.second] / NMI:>9.3f} mi")
    return lines


@dataclass(frozen=True)
class _KeyPoints:
    """Where one UAV is (east, north in m) at the start, when its manoeuvre starts and when it returns."""

    uav: str
    start: EastNorth
    onset: EastNorth | None
    back: EastNorth | None


def _key_points(res) -> list[_KeyPoints]:
    """Every UAV's key points on the flown trajectory: the onset of its first change (None: it holds) and the
    start of its return (None: held)."""
    from .summary import is_manoeuvre

    out = []
    for i, (u, m) in enumerate(zip(res.encounter.uavs, res.manoeuvres)):
        moves = is_manoeuvre(u, m.course_deg, m.speed)
        onset = min(m.turn_onset, m.brake_onset) if moves else math.nan
        back = m.return_time if moves and math.isfinite(m.return_time) else math.nan
        tr = res.trajectory([0.0 if math.isnan(onset) else onset, 0.0 if math.isnan(back) else back])
        at = [EastNorth(float(tr.x[i, j]), float(tr.y[i, j])) for j in (0, 1)]
        out.append(_KeyPoints(u.name, EastNorth(u.x, u.y), None if math.isnan(onset) else at[0],
                              None if math.isnan(back) else at[1]))
    return out


def _analytic_key_points(res, encounter) -> list[_KeyPoints]:
    """The analytic method's manoeuvres start at t = 0 and are held."""
    from .summary import is_manoeuvre

    return [_KeyPoints(u.name, EastNorth(u.x, u.y), EastNorth(u.x, u.y) if is_manoeuvre(u, m.course_deg, m.speed)
                       else None, None) for u, m in zip(encounter.uavs, res.motions)]


def _geo(frame: LocalFrame, point: EastNorth | None) -> GeoPoint | None:
    return None if point is None else frame.to_geodetic(point.east, point.north)


def _latlon(point: GeoPoint | None) -> str:
    return "-" if point is None else f"{point.lat_deg:.7f}, {point.lon_deg:.7f}"


def _positions_table(frame: LocalFrame | None, points: list[_KeyPoints]) -> list[str]:
    """The key points in WGS84 degrees, when the encounter came with geography (else nothing)."""
    if frame is None:
        return []
    o = frame.origin
    lines = ["", f"positions (WGS84 lat, lon in degrees; local frame origin {o.lat_deg:.7f}, {o.lon_deg:.7f}, "
                 f"{o.alt_m:g} m)",
             f"{'UAV':<8}{'start':>26}{'manoeuvre onset':>26}{'return':>26}"]
    for k in points:
        lines.append(f"{k.uav:<8}{_latlon(_geo(frame, k.start)):>26}{_latlon(_geo(frame, k.onset)):>26}"
                     f"{_latlon(_geo(frame, k.back)):>26}")
    return lines


def _origin_json(frame: LocalFrame | None) -> dict | None:
    o = None if frame is None else frame.origin
    return None if o is None else {"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m}


def _point_json(frame: LocalFrame, point: EastNorth | None) -> dict | None:
    p = _geo(frame, point)
    return None if p is None else {"lat_deg": p.lat_deg, "lon_deg": p.lon_deg}


def _positions_json(frame: LocalFrame | None, k: _KeyPoints) -> dict | None:
    """A manoeuvre's ``position`` (docs/json_format.md): null without geography."""
    if frame is None:
        return None
    return {"start": _point_json(frame, k.start), "onset": _point_json(frame, k.onset),
            "return": _point_json(frame, k.back)}


def _json(data) -> str:
    """JSON text with every non-finite number (an unlimited return time, no objective) as null."""
    def clean(x):
        if isinstance(x, float):
            return x if math.isfinite(x) else None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        return [clean(v) for v in x] if isinstance(x, (list, tuple)) else x

    return json.dumps(clean(data), indent=2, allow_nan=False)


def _approach_json(a) -> dict | None:
    return None if a is None else {"first": a.first, "second": a.second, "distance": a.distance, "time": a.time}


def _summary_json(summary) -> dict:
    """The summary's fields of both methods' JSON (docs/json_format.md)."""
    return {"smallest_separation": _approach_json(summary.closest), "manoeuvring": list(summary.manoeuvring)}


def _solve_json(res, check, frame: LocalFrame | None = None) -> dict:
    """The machine-readable result of ``solve`` (SI units, degrees for courses; docs/json_format.md)."""
    from .summary import summarise

    flown = {(s.first, s.second): s for s in check.separations}
    points = _key_points(res) if frame is not None else [None] * len(res.manoeuvres)
    return {
        "schema_version": JSON_SCHEMA_VERSION, "status": res.status.value, "reason": res.reason,
        "objective": res.objective, "method": res.stats.method, "verified": check.ok, "d_min": res.encounter.d_min,
        **_summary_json(summarise(res)), "origin": _origin_json(frame),
        "discrete_choices": None if res.coverage is None else {"combinations": res.coverage.combinations,
                                                               "every_one_solved": res.coverage.every_one_solved},
        "manoeuvres": [{"uav": m.uav, "course_deg": m.course_deg, "course_change_deg": m.course_change_deg,
                        "speed": m.speed, "turn_onset": m.turn_onset, "brake_onset": m.brake_onset,
                        "braking": m.braking, "return_time": m.return_time,
                        "time_loss": res.time_loss.get(m.uav, 0.0), "offset": res.offset.get(m.uav, 0.0),
                        "position": _positions_json(frame, k)}
                       for m, k in zip(res.manoeuvres, points)],
        "separations": [{"first": s.first, "second": s.second, "distance": s.distance, "time": s.time,
                         "flown": flown[(s.first, s.second)].distance if (s.first, s.second) in flown else None}
                        for s in res.separations],
        "zones": [{"uav": z.first, "zone": z.second, "distance": z.distance, "time": z.time}
                  for z in res.zone_clearances],
    }


def _analytic_json(res, encounter, frame: LocalFrame | None = None) -> dict:
    """The machine-readable result of ``solve --method analytic`` (SI units, degrees for courses;
    docs/json_format.md)."""
    from .summary import analytic_separations, summarise_analytic

    points = _analytic_key_points(res, encounter)
    # objective: the nearest safe point's distance from the programme, in the metric of its kind
    return {"schema_version": JSON_SCHEMA_VERSION, "status": res.status.value, "reason": res.reason,
            "objective": res.cost, "method": "analytic", "manoeuvre": res.kind.value,
            "pair": [res.pair.first, res.pair.second], "acceptable": res.joint.acceptable, "d_min": encounter.d_min,
            **_summary_json(summarise_analytic(res, encounter)), "origin": _origin_json(frame),
            "manoeuvres": [{"uav": m.uav, "course_deg": m.course_deg, "speed": m.speed,
                            "position": _positions_json(frame, k)} for m, k in zip(res.motions, points)],
            "separations": [_approach_json(s) for s in analytic_separations(res)],
            "zones": [{"uav": z.first, "zone": z.second, "distance": z.distance, "time": z.time}
                      for z in res.joint.zones]}


def _analytic_cost(res) -> str:
    """The analytic objective with its unit: the nearest safe point's distance from the programme."""
    from .analytic import ManoeuvreKind

    if res.kind is ManoeuvreKind.SPEEDS:
        return f"{res.cost / KNOT:.2f} kn (speed change)"
    if res.kind is ManoeuvreKind.COURSE_SPEED:
        return f"{res.cost:.2f}° (course change, a speed change counted at 0.1 kn per degree)"
    return f"{res.cost:.2f}° (course change)"


def _analytic_report(scenario, res, factor: float) -> str:
    """The summary (pair, status, manoeuvre and its cost, smallest separation, who manoeuvres), each UAV's
    motion, and the pairs and zones that come within ``factor`` of their limit after it."""
    from .summary import summarise_analytic

    summary = summarise_analytic(res, scenario.encounter, factor)
    lines = [f"analytic method on the most dangerous pair {res.pair.first}-{res.pair.second} "
             f"(D_min {res.pair.distance / NMI:.3f} mi; instantaneous manoeuvres)",
             _status(res.status, res.reason), f"acceptable: {'yes' if res.joint.acceptable else 'NO'}",
             f"manoeuvre: {res.kind.value}, cost {_analytic_cost(res)}", *_summary_lines(summary), "",
             f"{'UAV':<8}{'course (deg)':>30}{'speed (kn)':>18}"]
    for u, m in zip(scenario.encounter.uavs, res.motions):
        lines.append(f"{u.name:<8}{f'{_deg(u.course_deg)}° → {_deg(m.course_deg)}°':>30}"
                     f"{f'{u.speed / KNOT:.2f} → {m.speed / KNOT:.2f}':>18}")
    radius = {z.name: z.radius for z in scenario.encounter.zones}
    lines += ["", _close_heading(summary, "joint check of the manoeuvre: pairs")]
    lines += [f"  {s.first}-{s.second}: D_min {s.distance / NMI:.3f} mi at {s.time:.1f} s" for s in summary.close]
    lines += [f"  {z.first}-zone {z.second}: {z.distance / NMI:.3f} mi from its centre at {z.time:.1f} s"
              for z in _close_zones(res.joint.zones, radius, factor)]
    lines += _positions_table(scenario.frame, _analytic_key_points(res, scenario.encounter))
    return "\n".join(lines)


def _plot_solve(res, target, stem: str) -> list[Path]:
    """A file: trajectories beside separations; a folder: one figure each, and the bands."""
    from .figures import bands_figure, resolution_figure, separation_figure, trajectories_figure

    if not target.folder:
        resolution_figure(res).savefig(target.path, dpi=110)
        return [target.path]
    figures = {"trajectories": trajectories_figure(res), "separation": separation_figure(res),
               "bands": bands_figure(res.encounter)}
    paths = []
    for kind, fig in figures.items():
        paths.append(target.beside(stem, kind))
        fig.savefig(paths[-1], dpi=110)
    return paths


def _figure_target(path: Path | None):
    """The ``--plot`` target, refused before any solve if it cannot be written (None: no figures)."""
    from .figures import FigureTarget

    return None if path is None else FigureTarget.check("--plot", path)


def _animation_target(args) -> Path | None:
    """The ``--animate`` file, refused before any solve if it cannot be written (None: no animation)."""
    from .animation import check_target

    if args.animate is None:
        if args.frames is not None:
            raise InvalidInputError("--frames is the number of frames of --animate, which is not given")
        return None
    if args.method == "analytic":
        raise InvalidInputError("--animate draws the optimiser's resolution: not with --method analytic")
    return check_target(args.animate, "--animate")


def _load_scenario(args):
    """The encounter file, or the BlueSky scenario (``.scn``) with ``--d-min`` and ``--vehicle``."""
    if args.file.suffix.lower() == ".scn":
        from .bluesky import load_scn
        from .vehicle import Vehicle

        if args.d_min is None:
            raise InvalidInputError(f"{args.file}: a BlueSky scenario carries no separation: give --d-min METRES")
        vehicle = Vehicle.ideal() if args.vehicle in (None, "ideal") else Vehicle.load(args.vehicle)
        return load_scn(args.file, args.d_min, vehicle)
    from .scenario import load_scenario

    for option, value in (("--d-min", args.d_min), ("--vehicle", args.vehicle)):
        if value is not None:
            raise InvalidInputError(f"{option} is for BlueSky scenarios (.scn); {args.file} gives its own")
    return load_scenario(args.file)


def _scn_target(path: Path | None) -> Path | None:
    """The ``--export-scn`` file, refused before any solve if it cannot be written."""
    from ._checks import writable_folder

    if path is None:
        return None
    if path.is_dir():
        raise InvalidInputError(f"--export-scn {str(path)!r} is a folder, not a file")
    writable_folder("--export-scn", path.parent)
    return path


def _export_scn(path: Path, scenario, manoeuvres, status, out) -> None:
    """Write the resolution as a BlueSky scenario (a frame at 0°, 0° for an encounter without geography)."""
    from .bluesky import write_scn

    if not status.solved:
        print(f"--export-scn: {path} not written: status {status.value} carries no manoeuvre to fly", file=sys.stderr)
        return
    frame = scenario.frame
    if frame is None:
        frame = LocalFrame(GeoPoint(0.0, 0.0))
        print("--export-scn: the encounter has no geography: its origin is placed at 0°N 0°E", file=sys.stderr)
    print(f"wrote {write_scn(path, scenario.encounter, frame, manoeuvres, scenario.name)}", file=out)


def _analytic_manoeuvres(res, encounter) -> list:
    """The analytic method's motions as manoeuvres flown from t = 0 and held."""
    from .resolution import Manoeuvre

    return [Manoeuvre(m.uav, m.course_deg, m.speed, 0.0, 0.0, "none" if m.speed == u.speed else "instant", math.inf,
                      (m.course_deg - u.course_deg + 180.0) % 360.0 - 180.0)
            for u, m in zip(encounter.uavs, res.motions)]


def _cmd_solve(args) -> int:
    from .optimiser import solve
    from .options import SolverOptions

    scenario = _load_scenario(args)
    target = _figure_target(args.plot)
    movie = _animation_target(args)
    export = _scn_target(args.export_scn)
    out = sys.stderr if args.json else sys.stdout
    if args.method == "analytic":
        from .analytic import resolve_analytic

        given = [flag for flag, value in (("--tol", args.tol), ("--max-iter", args.max_iter)) if value is not None]
        if given:
            raise InvalidInputError(f"{' and '.join(given)}: options of the NLP methods, not of --method analytic")

        res = resolve_analytic(scenario.encounter, scenario.limits)
        print(_json(_analytic_json(res, scenario.encounter, scenario.frame)) if args.json
              else _analytic_report(scenario, res, args.pairs_within))
        if export is not None:
            _export_scn(export, scenario, _analytic_manoeuvres(res, scenario.encounter), res.status, out)
        return 0 if res.status.solved else 1
    with _StopOnInterrupt() as interrupt:
        res = solve(scenario.encounter, method=args.method, weights=scenario.weights, limits=scenario.limits,
                    qp_solver=args.qp_solver, time_limit=args.time_limit, should_stop=interrupt.requested,
                    progress=None if args.quiet else _ProgressLine(),
                    solver_options=SolverOptions(tol=args.tol, max_iter=args.max_iter), every_choice=args.every_choice)
    check = res.verify()
    print(_json(_solve_json(res, check, scenario.frame)) if args.json
          else _solve_report(scenario, res, check, args.pairs_within))
    if target is not None:
        for path in _plot_solve(res, target, scenario.name):
            print(f"wrote {path}", file=out)
    if movie is not None:
        from .animation import FRAMES, caption, save_animation

        frames = FRAMES if args.frames is None else args.frames
        print(f"wrote {save_animation(res, movie, frames=frames, title=f'{scenario.name}: {caption(res)}')}",
              file=out)
    if export is not None:
        _export_scn(export, scenario, res.manoeuvres, res.status, out)
    if res.status is Status.INTERRUPTED:
        return EXIT_INTERRUPTED
    if res.status is Status.TIME_LIMIT:  # (with no answer yet, nothing to fly)
        return EXIT_CUT_SHORT if check.ok else 1
    return 0 if res.status.solved and check.ok else 1


class _StopOnInterrupt:
    """Ctrl-C during a solve asks it to stop (between its NLP solves) instead of raising: CasADi would
    swallow the interrupt inside a solve, and a traceback would lose the answer found so far."""

    def __init__(self) -> None:
        self.pressed = False

    def requested(self) -> bool:
        return self.pressed

    def __enter__(self) -> _StopOnInterrupt:
        self.previous = signal.signal(signal.SIGINT, self._press)
        return self

    def __exit__(self, *exc) -> None:
        signal.signal(signal.SIGINT, self.previous)

    def _press(self, signum, frame) -> None:
        if not self.pressed:
            print("interrupted: finishing the NLP solve under way, then the best answer so far", file=sys.stderr)
        self.pressed = True


class _ProgressLine:
    """A solve's progress on standard error, once it has run :data:`PROGRESS_AFTER` s, then at most once a second."""

    def __init__(self) -> None:
        self.next = PROGRESS_AFTER

    def __call__(self, progress) -> None:
        if progress.elapsed >= self.next:
            self.next = progress.elapsed + 1.0
            best = "none yet" if progress.best_objective is None else f"{progress.best_objective:.6g}"
            print(f"{progress.elapsed:6.1f} s  {progress.solves} NLP solves, best objective {best}  ({progress.last})",
                  file=sys.stderr, flush=True)


def _cmd_areas(args) -> int:
    from .figures import areas_figure, bands_figure
    from .scenario import load_scenario

    from .analytic import most_dangerous_pair

    scenario = load_scenario(args.file)
    enc = scenario.encounter
    worst = None if args.pair else most_dangerous_pair(enc)
    a, b = (enc.index(n) for n in (args.pair or (worst.first, worst.second)))
    if a == b:
        raise InvalidInputError(f"--pair needs two different UAVs, got {args.pair!r}")
    names = (enc.uavs[a].name, enc.uavs[b].name)
    target = _figure_target(args.plot)
    path = target.main(scenario.name, "areas")
    areas_figure(enc.pair(a, b), names=names).savefig(path, dpi=100)
    print(f"wrote {path} (pair {names[0]}-{names[1]})")
    if len(enc.uavs) > 2:
        bands = target.beside(scenario.name, "bands")
        bands_figure(enc).savefig(bands, dpi=100)
        print(f"wrote {bands} (bands of all {len(enc.uavs)} UAVs)")
    return 0


def _cmd_study(args) -> int:
    try:
        from .study import study_main
    except ImportError as exc:
        raise DeconflictError(f"sensitivity studies are not available: {exc}") from exc
    # only when given (None is study_main's default): the call without it is as before
    given = {key: value for key, value in (("chunk_size", args.chunk_size), ("max_hours", args.max_hours))
             if value is not None}
    return study_main(args.file, args.out, workers=args.workers, scheduler=args.scheduler, **given)


def _cmd_example(args) -> int:
    title, pair = EXAMPLES[args.name]
    print(title)
    print(describe(pair))
    return 0


def _version() -> str:
    """The installed package's version (its metadata: one source, pyproject.toml)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("deconflict_opt")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def _positive(what: str):
    """An argparse type: a finite number > 0, refused in the words ``what`` (a factor, a distance, ...)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return value
    return parse


_factor = _positive("a number > 0")
_metres = _positive("a distance > 0 in metres")
_seconds = _positive("a duration > 0 in seconds")


def _integer(low: int):
    """An argparse type: an integer >= ``low``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
        return value
    return parse


_EPILOG = f"""exit codes:
  0    a manoeuvre found (or none needed) and confirmed by the independent simulation
  1    none: the status says why (infeasible, iteration_limit, ...)
  2    bad input: the message names the file, the field and the value
  {EXIT_CUT_SHORT}    time_limit: the best answer found in the time, verified, not proven the cheapest
  {EXIT_INTERRUPTED}  interrupted (Ctrl-C): the best answer so far printed
  {EXIT_BROKEN_PIPE}  the reader stopped reading (| head), quietly

encounter file schema: python -c 'import deconflict_opt.scenario as s; help(s)'"""

_frames = _integer(2)
_iterations = _integer(1)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="deconflict", description=__doc__.splitlines()[0], epilog=_EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("example", help="resolve one of the paper's encounters analytically")
    ex.add_argument("name", nargs="?", default="fig7", choices=sorted(EXAMPLES))
    ex.set_defaults(run=_cmd_example)
    so = sub.add_parser("solve", help="resolve an encounter file: manoeuvres, separations, status")
    so.add_argument("file", type=Path, help="encounter file (TOML), or a BlueSky scenario (.scn; with --d-min)")
    so.add_argument("--method", choices=["ipopt", "sqp", "sqpmethod", "analytic"], default="ipopt")
    so.add_argument("--json", action="store_true", help="machine-readable output, every pair (docs/json_format.md)")
    so.add_argument("--pairs-within", type=_factor, default=CLOSE_FACTOR, metavar="F",
                    help=f"list the pairs that come within F times d_min (default {CLOSE_FACTOR:g})")
    so.add_argument("--plot", type=Path, default=None, metavar="FILE_OR_DIR",
                    help="a file with a suffix (.png, .svg, .pdf, ...: trajectories and separations) or a folder "
                         "(one PNG per figure, and the bands)")
    so.add_argument("--animate", type=Path, default=None, metavar="OUT.gif",
                    help="the resolution as a moving picture: .gif, .mp4 (needs ffmpeg) or .html (a player)")
    so.add_argument("--frames", type=_frames, default=None, metavar="N",
                    help="frames of --animate (default 100, at 10 per second)")
    so.add_argument("--d-min", type=_metres, default=None, metavar="METRES",
                    help="the permitted distance, for a BlueSky scenario (which carries none)")
    so.add_argument("--vehicle", default=None, metavar="NAME",
                    help="every UAV's vehicle, for a BlueSky scenario: 'ideal' (default) or a shipped model")
    so.add_argument("--export-scn", type=Path, default=None, metavar="OUT.scn",
                    help="write the resolution as a BlueSky scenario: CRE lines, timed HDG and SPD commands")
    so.add_argument("--time-limit", type=_seconds, default=None, metavar="S",
                    help=f"start no NLP solve after S seconds: print the best answer so far (exit {EXIT_CUT_SHORT})")
    so.add_argument("--qp-solver", default="osqp", metavar="NAME",
                    help="the QP solver of --method sqp (any installed qpsolvers back-end; default osqp)")
    so.add_argument("--tol", type=_factor, default=None, metavar="TOL",
                    help="the NLP back-end's convergence tolerance (default: its own; SolverOptions.tol)")
    so.add_argument("--max-iter", type=_iterations, default=None, metavar="N",
                    help="iterations per NLP solve (default: the back-end's own; SolverOptions.max_iter)")
    so.add_argument("--every-choice", action="store_true",
                    help="solve every combination of passing sides, turn directions and speed laws, however many "
                         "(default: up to 64, two UAVs; three that may turn and brake have 512)")
    so.add_argument("--quiet", action="store_true", help="no progress on standard error")
    so.set_defaults(run=_cmd_solve)
    ar = sub.add_parser("areas", help="draw the dangerous areas and bands of an encounter")
    ar.add_argument("file", type=Path)
    ar.add_argument("--plot", type=Path, required=True, metavar="FILE_OR_DIR",
                    help="a file (.png, .svg, ...; the bands of all UAVs beside it as FILE_bands) or a folder")
    ar.add_argument("--pair", nargs=2, metavar=("UAV", "UAV"), default=None,
                    help="the pair to draw (default: the most dangerous)")
    ar.set_defaults(run=_cmd_areas)
    st = sub.add_parser("study", help="a sensitivity study")
    st.add_argument("file", type=Path, help="study file (TOML)")
    st.add_argument("--out", type=Path, required=True, metavar="DIR")
    where = st.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="a Dask scheduler")
    st.add_argument("--chunk-size", type=int, default=None, metavar="N",
                    help="samples per chunk file (default: the study file's, else a few chunks per worker, "
                         "each a few seconds of solves)")
    st.add_argument("--max-hours", type=float, default=None, metavar="H",
                    help="run a study estimated (from a few timed solves) to take longer than H hours (default 24)")
    st.set_defaults(run=_cmd_study)
    return parser


def _quiet_stdout() -> None:
    """Point standard output at the null device: after a closed pipe, so that the interpreter's last
    flush at exit does not fail again (and print 'Exception ignored ... BrokenPipeError')."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # not a file descriptor (a test's captured output): nothing to flush at exit
        pass


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        code = args.run(args)
        sys.stdout.flush()  # here, not at exit: a reader that stopped (| head) is found while it can be handled
        return code
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt:  # (outside a solve, which stops by itself: loading, building, drawing)
        print(f"{parser.prog} {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except DeconflictError as exc:
        print(f"{parser.prog} {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
