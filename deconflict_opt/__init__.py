"""deconflict_opt — optimisation-based trajectory deconfliction for UAVs.

The public API is listed here and imported lazily, so that ``import
deconflict_opt`` stays light and the analytic method runs on numpy alone.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Pair": "encounter", "UAV": "encounter", "Encounter": "encounter", "CourseSector": "encounter", "KeepOutZone": "encounter",
    "Vehicle": "vehicle", "Braking": "vehicle", "Autopilot": "vehicle", "available_models": "vehicle",
    "simulate": "flight.closed_loop", "plan": "flight.closed_loop",
    "Status": "status",
    "solve": "optimiser.solver", "Method": "optimiser.solver", "Weights": "options", "Limits": "options", "SolverOptions": "options",
    "Resolution": "resolution", "Manoeuvre": "resolution", "Alternative": "resolution", "SpeedLaw": "dynamics",
    "NMI": "units", "KNOT": "units",
    "Scenario": "scenario", "load_encounter": "scenario", "load_scenario": "scenario",
    "DeconflictError": "errors", "InvalidInputError": "errors", "InvalidTypeError": "errors",
    "ModelFileError": "errors",
}
_MODULES = {
    "analytic": "analytic", "braking": "braking", "angles": "angles", "units": "units", "dynamics": "dynamics",
    "simulation": "simulation", "flight": "flight", "autopilot": "flight.autopilot",
    "closed_loop": "flight.closed_loop", "figures": "figures", "animation": "animation", "scenario": "scenario",
}
"""Modules exported by name (the flight-control ones live in :mod:`.flight`)."""

__all__ = sorted({*_EXPORTS, *_MODULES})


def __getattr__(name: str):
    if name in _MODULES:
        return importlib.import_module(f".{_MODULES[name]}", __name__)
    if name not in _EXPORTS:
        raise AttributeError(f"module 'deconflict_opt' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)


def __dir__() -> list[str]:
    return __all__
