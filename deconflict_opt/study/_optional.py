"""The study extra's dependencies, imported only when used."""

from __future__ import annotations

def require(module: str):
    """Import an optional dependency of the study extra, or say what to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"deconflict_opt.study needs {module.split('.')[0]!r}: "
                          "pip install 'deconflict_opt[study]'") from None
