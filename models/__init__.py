"""Vehicle model files (TOML), shipped inside the package as ``deconflict_opt.models``."""
