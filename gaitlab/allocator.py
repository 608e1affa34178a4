"""Process-wide memory-allocator setting for gaitlab's own processes (CLI, batch workers).

gaitlab's stages run long chains of numpy operations on arrays of 0.4–10 MB (a 50,000-frame
trial).  glibc's malloc serves blocks above its mmap threshold with a fresh ``mmap`` and
returns them with ``munmap`` on free, so every temporary of that size costs page faults on
first touch.  Raising the mmap threshold to 32 MiB (and the trim threshold to 64 MiB, so freed
heap stays mapped for the next temporary) keeps those arrays on the heap: on the 450-stride
synthetic walk the inverse-dynamics computation made ~3,500 minor page faults per run with
glibc's defaults and ~1,250 with these settings, and ran ~5 % faster (median of six alternating
processes: 2.87 vs 3.01 µs/frame, 2026-12-14).  The cost is at most 64 MiB of freed
memory kept by the process.

Only the entry points call :func:`tune_allocator` (``gaitlab`` console command, batch workers,
the benchmarks that measure them); importing gaitlab as a library changes nothing.  Set
``GAITLAB_MALLOC_TUNING=0`` to keep the allocator's defaults.  Other C libraries (macOS,
musl) are left alone.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

#: glibc ``mallopt`` parameters (``<malloc.h>``).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Blocks up to this size come from the heap instead of their own mmap, bytes (glibc's dynamic maximum
#: on 64-bit systems).
MMAP_THRESHOLD_BYTES = 32 << 20
#: Freed memory at the top of the heap kept for reuse before it is returned to the system, bytes.
TRIM_THRESHOLD_BYTES = 64 << 20

_done: bool | None = None


def tune_allocator() -> bool:
    """Apply the thresholds above once per process (glibc only); True when they are in effect."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if os.environ.get("GAITLAB_MALLOC_TUNING", "1").strip() == "0" or not sys.platform.startswith("linux"):
        return _done
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (e.g. musl has no mallopt)
        return _done
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(mallopt(M_TRIM_THRESHOLD,
                                                                                   TRIM_THRESHOLD_BYTES))
    return _done
