"""The environment a non-Python FMI host needs to run the FMUs.

pythonfmu's binary embeds Python but does not link libpython: a C host must preload the
interpreter's shared library (``LD_PRELOAD``), point ``PYTHONHOME`` at the installation whose
standard library it should use, and keep ``PYTHONPATH`` empty so that only the FMU's own
``resources/`` (the standard-library-only part of :mod:`fiac`) is imported.

Standard library only.
"""

from __future__ import annotations

import shlex
import sys
import sysconfig
from collections.abc import Mapping
from pathlib import Path


def libpython_path() -> Path:
    """Path of the running interpreter's libpython shared library.

    Raises RuntimeError when the interpreter was built without a shared libpython (then no
    C host can load the FMUs with it).
    """
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    candidates = [sysconfig.get_config_var(name) for name in ("INSTSONAME", "LDLIBRARY")]
    for name in candidates:
        if name and (".so" in name or name.endswith(".dylib")):
            path = Path(libdir, name)
            if path.is_file():
                return path
    raise RuntimeError(
        f"no shared libpython found for {sys.executable} (LIBDIR={libdir!r}, "
        f"INSTSONAME/LDLIBRARY={candidates!r}); the interpreter must be built with "
        "--enable-shared to run the FMUs in a C host"
    )


def host_environment() -> dict[str, str]:
    """``LD_PRELOAD``, ``PYTHONHOME`` and ``PYTHONPATH`` for running the FMUs in a C host."""
    return {
        "LD_PRELOAD": str(libpython_path()),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": "",
    }


def format_environment(env: Mapping[str, str]) -> str:
    """``export NAME=value`` lines (shell-quoted) for ``env``, one per variable."""
    return "\n".join(f"export {name}={shlex.quote(value)}" for name, value in env.items())
