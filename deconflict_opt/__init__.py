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
    "simulate": "closed_loop", "plan": "closed_loop",
    "Status": "status",
    "solve": "optimiser", "Method": "optimiser", "Weights": "options", "Limits": "options", "SolverOptions": "options",
    "Resolution": "resolution", "Manoeuvre": "resolution",
    "NMI": "units", "KNOT": "units",
    "Scenario": "scenario", "load_encounter": "scenario", "load_scenario": "scenario",
    "DeconflictError": "errors", "InvalidInputError": "errors", "InvalidTypeError": "errors",
    "ModelFileError": "errors",
    "analytic": None, "braking": None, "angles": None, "units": None, "dynamics": None, "simulation": None,
    "autopilot": None, "closed_loop": None,
    "figures": None, "animation": None, "scenario": None,
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'deconflict_opt' has no attribute {name!r}")
    module = importlib.import_module(f".{_EXPORTS[name] or name}", __name__)
    return module if _EXPORTS[name] is None else getattr(module, name)


def __dir__() -> list[str]:
    return __all__
