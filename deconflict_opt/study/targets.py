"""What a study parameter sets: parsing a target (``"uav[1].speed"``) and applying a value to an encounter.

Grammar in :mod:`deconflict_opt.study`.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

from ..encounter import Encounter, KeepOutZone, unit_vector
from ..errors import InvalidInputError


PAIR_FIELDS = ("bearing_deg", "distance", "course1_deg", "speed1", "course2_deg", "speed2")
UAV_FIELDS = ("x", "y", "course_deg", "speed")
VEHICLE_FIELDS = ("min_speed", "max_speed", "max_turn_rate_deg_s", "turn_lag", "max_accel")
BRAKING_FIELDS = ("mass", "mu", "v_p")
ZONE_FIELDS = ("x", "y", "radius")
_TARGET = re.compile(r"(?P<kind>d_min|pair|uav|vehicle|zone)(?:\[(?P<which>[^\]]+)\])?"
                     r"(?P<vehicle>\.vehicle)?(?:\.(?P<field>\w+))?")


@dataclass(frozen=True)
class _Target:
    """A parsed target: ``kind`` is d_min, pair, uav, vehicle or zone; ``which`` a UAV or zone (index or
    name; None for every UAV's vehicle)."""

    kind: str
    field: str = ""
    which: int | str | None = None


def parse_target(text: str) -> _Target:
    m = _TARGET.fullmatch(text)
    if m is None:
        raise InvalidInputError(f"Parameter.target: cannot read {text!r}; expected d_min, pair.<field>, "
                                "uav[<i|name>].<field>, [uav[<i|name>].]vehicle.<field> or zone[<i|name>].<field>")
    kind, which, on_vehicle, name = m["kind"], m["which"], m["vehicle"], m["field"] or ""
    which = int(which) if which is not None and which.isdigit() else which
    kind = "vehicle" if on_vehicle else kind
    indexed = m["kind"] in ("uav", "zone")
    fields_of = {"d_min": ("",), "pair": PAIR_FIELDS, "uav": UAV_FIELDS, "zone": ZONE_FIELDS,
                 "vehicle": VEHICLE_FIELDS + BRAKING_FIELDS}[kind]
    if (which is not None) != indexed or (on_vehicle and m["kind"] != "uav") or name not in fields_of:
        raise InvalidInputError(f"Parameter.target: {text!r} is not a known quantity; {kind} fields: "
                                f"{[f for f in fields_of if f]}")
    return _Target(kind, name, which)


def quantity_key(enc: Encounter, target: _Target) -> tuple:
    """What a target sets, with its UAV or zone resolved to one spelling (``uav[1]`` = ``uav[UAV2]``)."""
    which = target.which
    if which is not None:
        which = _zone(enc, which).name if target.kind == "zone" else enc.uavs[enc.index(which)].name
    return target.kind, target.field, which


def apply(enc: Encounter, target: _Target, value: float) -> Encounter:
    """The encounter with one quantity set (validated by the library's own classes)."""
    replace = dataclasses.replace
    uavs = list(enc.uavs)
    if target.kind == "d_min":
        return replace(enc, d_min=value)
    if target.kind == "pair":
        p = replace(enc.pair(0, 1), **{target.field: value})
        a, b = uavs[0], uavs[1]
        bx, by = unit_vector(math.radians(p.bearing_deg))
        uavs[0] = replace(a, course_deg=p.course1_deg, speed=p.speed1)
        uavs[1] = replace(b, x=a.x + p.distance * float(bx), y=a.y + p.distance * float(by),
                          course_deg=p.course2_deg, speed=p.speed2)
    elif target.kind == "uav":
        i = enc.index(target.which)
        uavs[i] = replace(uavs[i], **{target.field: value})
    elif target.kind == "vehicle":
        for i in range(len(uavs)) if target.which is None else (enc.index(target.which),):
            uavs[i] = replace(uavs[i], vehicle=_vehicle_with(uavs[i].vehicle, target.field, value))
    else:
        zone = _zone(enc, target.which)
        hazards = tuple(replace(h, **{target.field: value}) if h is zone else h for h in enc.hazards)
        return replace(enc, hazards=hazards)
    return replace(enc, uavs=tuple(uavs))


def _vehicle_with(vehicle, name: str, value: float):
    if name not in BRAKING_FIELDS:
        return dataclasses.replace(vehicle, **{name: value})
    if vehicle.braking is None:
        raise InvalidInputError(f"vehicle {vehicle.name!r} has no braking law: cannot set its {name}")
    return dataclasses.replace(vehicle, braking=dataclasses.replace(vehicle.braking, **{name: value}))


def _zone(enc: Encounter, which: int | str) -> KeepOutZone:
    zones = enc.zones
    if isinstance(which, int) and which < len(zones):
        return zones[which]
    named = [z for z in zones if z.name == which]
    if not named:
        raise InvalidInputError(f"Parameter.target: no keep-out zone {which!r}; have {[z.name for z in zones]}")
    return named[0]
