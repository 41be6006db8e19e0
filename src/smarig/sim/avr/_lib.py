"""Compile the C harness against libsimavr at run time and load it with ctypes.

The shared library is built once per source version into a cache folder
(``$SMARIG_CACHE_DIR`` or ``~/.cache/smarig``), never into the source tree.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import threading
from pathlib import Path

from smarig.errors import SmarigError

log = logging.getLogger(__name__)

_SOURCE = Path(__file__).with_name("harness.c")
_LOCK = threading.Lock()
_LIB: ctypes.CDLL | None = None


class AvrSimError(SmarigError):
    """The simavr harness could not be built, loaded or run."""


def cache_dir() -> Path:
    """Folder for run-time build products (harness library)."""
    root = os.environ.get("SMARIG_CACHE_DIR")
    base = (
        Path(root)
        if root
        else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "smarig"
    )
    return base / "avrsim"


def toolchain_missing() -> list[str]:
    """Names of the host tools or headers the harness needs but cannot find."""
    missing = []
    if shutil.which("cc") is None:
        missing.append("cc")
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        missing.append("libsimavr-dev (/usr/include/simavr/sim_avr.h)")
    if not Path("/usr/include/libelf.h").exists() and not Path("/usr/include/gelf.h").exists():
        missing.append("libelf-dev")
    return missing


def build_library() -> Path:
    """Compile ``harness.c`` into the cache folder if not built yet; return its path."""
    src = _SOURCE.read_bytes()
    tag = hashlib.sha256(src).hexdigest()[:12]
    out = cache_dir() / f"libsmarig_avrsim-{tag}.so"
    if out.exists():
        return out
    missing = toolchain_missing()
    if missing:
        raise AvrSimError(
            f"building the simavr harness: expected cc, libsimavr-dev and libelf-dev, "
            f"missing {', '.join(missing)} (run scripts/install-avr.sh)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    cmd = [
        "cc",
        "-O2",
        "-shared",
        "-fPIC",
        "-Wall",
        "-o",
        str(tmp),
        str(_SOURCE),
        "-lsimavr",
        "-lelf",
    ]
    log.info("building simavr harness: %s", " ".join(cmd))
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise AvrSimError(
            f"compiling {_SOURCE} failed (exit {res.returncode}): {res.stderr.strip()[-2000:]}"
        )
    os.replace(tmp, out)
    return out


def load_library() -> ctypes.CDLL:
    """The loaded harness library (built on first use)."""
    global _LIB
    with _LOCK:
        if _LIB is None:
            lib = ctypes.CDLL(str(build_library()))
            p, u8, u16, u32, u64, i = (
                ctypes.c_void_p,
                ctypes.c_uint8,
                ctypes.c_uint16,
                ctypes.c_uint32,
                ctypes.c_uint64,
                ctypes.c_int,
            )
            sig = {
                "hx_new": (p, [ctypes.c_char_p, u32, ctypes.c_char_p, i]),
                "hx_free": (None, [p]),
                "hx_config_wire": (i, [p, i, u16, u8, u16, u16, u16, u8, i, i, i]),
                "hx_set_stale_cycles": (None, [p, u64]),
                "hx_set_tables": (None, [p, ctypes.POINTER(u16)]),
                "hx_resolve_pending": (i, [p]),
                "hx_run": (i, [p, u64, u64]),
                "hx_cycle": (u64, [p]),
                "hx_reset": (None, [p]),
                "hx_take_on_cycles": (None, [p, ctypes.POINTER(ctypes.c_double)]),
                "hx_level_now": (i, [p, i]),
                "hx_peek": (u8, [p, u16]),
                "hx_poke_flash": (ctypes.c_int32, [p, u32, u16]),
                "hx_counters": (None, [p, ctypes.POINTER(u32)]),
                "hx_uart_write": (i, [p, ctypes.c_char_p, i]),
                "hx_uart_pending_in": (i, [p]),
                "hx_uart_available": (i, [p]),
                "hx_uart_read": (i, [p, ctypes.c_char_p, i]),
                "hx_tx_total": (u64, [p]),
            }
            for name, (res, args) in sig.items():
                fn = getattr(lib, name)
                fn.restype = res
                fn.argtypes = args
            _LIB = lib
        return _LIB
