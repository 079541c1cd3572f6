"""Compiled NLPs kept across processes: CasADi's serialization in the user's cache directory.

Building an NLP structure (the SX graphs in Python, the derivatives with common subexpressions
eliminated, the IPOPT instances) takes seconds, and every process paid it again. Each structure's
CasADi Functions are stored here once built, in one folder per structure, and loaded by later
processes (:meth:`.CompiledNLP.cached`). A folder's name is a hash of the structure's repr, the NLP
class, the package and CasADi versions and the source of the modules that build the graphs: a code
change never loads stale graphs (old folders are simply no longer read).

The folder is ``$DECONFLICT_OPT_CACHE_DIR`` when set (an empty value or ``off`` disables the cache),
else ``$XDG_CACHE_HOME/deconflict_opt`` or ``~/.cache/deconflict_opt``; deleting it clears the cache.
Files are written to a temporary name and renamed (atomic on POSIX and Windows), so that processes
of a pool never read a half-written file; each carries a checksum of its payload, and a file that is
unreadable, corrupt or of another format is ignored (and overwritten once rebuilt).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path

import casadi as ca

ENV = "DECONFLICT_OPT_CACHE_DIR"
DISABLED = ("", "off")
"""Values of :data:`ENV` that disable the cache."""
SOURCES = ("optimiser/formulation.py", "optimiser/dynamic/formulation.py", "optimiser/closest_search.py",
           "dynamics.py", "optimiser/nlp_cache.py")
"""The package's modules whose code decides the graphs (their source is part of the key), by path in the package."""
FORMAT = 1
SUFFIX = ".casadi"


def directory() -> Path | None:
    """The cache folder (read from the environment on every call), None when disabled."""
    value = os.environ.get(ENV)
    if value is not None:
        return None if value.strip().lower() in DISABLED else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "deconflict_opt"


@functools.cache
def fingerprint() -> str:
    """A hash of what, besides the structure, the stored graphs depend on: versions and source code."""
    from .. import __version__

    digest = hashlib.sha256(f"{FORMAT} {__version__} {ca.__version__}".encode())
    package = Path(__file__).parents[1]
    for name in SOURCES:
        digest.update((package / name).read_bytes())
    return digest.hexdigest()


def key(structure, kind: type) -> str:
    """The name of a structure's folder (``kind``: the NLP class that builds it)."""
    text = f"{kind.__module__}.{kind.__qualname__} {structure!r} {fingerprint()}"
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def entry(structure, kind: type) -> Entry | None:
    """The cache entry of a structure, None when the cache is disabled."""
    folder = directory()
    return None if folder is None else Entry(folder / key(structure, kind))


class Entry:
    """One structure's folder: bundles of named Functions, one file each.

    A bundle is serialized in one stream, so that the expression nodes its Functions share are
    stored and loaded once.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def path(self, bundle: str) -> Path:
        return self.folder / f"{bundle}{SUFFIX}"

    def load(self, bundle: str) -> dict[str, ca.Function] | None:
        """The bundle's Functions by name, None when it is missing or unreadable."""
        try:
            header, payload = self.path(bundle).read_bytes().split(b"\n", 1)
            meta = json.loads(header)
            if meta.get("format") != FORMAT or meta.get("sha256") != hashlib.sha256(payload).hexdigest():
                return None  # (checked before CasADi parses it: a damaged stream could crash it)
            stream = ca.StringDeserializer(payload.decode("ascii"))
            functions = {name: stream.unpack() for name in meta["names"]}
        except (OSError, ValueError, KeyError, TypeError, RuntimeError):
            return None
        if not all(isinstance(f, ca.Function) for f in functions.values()):
            return None
        return functions

    def save(self, bundle: str, functions: dict[str, ca.Function]) -> None:
        """Store a bundle atomically; a cache that cannot be written is left alone (it only saves time)."""
        stream = ca.StringSerializer()
        for function in functions.values():
            stream.pack(function)
        payload = stream.encode().encode("ascii")
        header = json.dumps({"format": FORMAT, "names": list(functions),
                             "sha256": hashlib.sha256(payload).hexdigest()}).encode()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            _write_atomic(self.path(bundle), header + b"\n" + payload)
        except OSError:
            pass


def _write_atomic(path: Path, data: bytes) -> None:
    """Write to a temporary file in the same folder, then rename it onto ``path``."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
