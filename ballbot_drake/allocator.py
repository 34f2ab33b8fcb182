"""A faster malloc for the processes that simulate (Linux).

Drake's discrete step with contact allocates and frees many small blocks:
the SAP solver builds its model, its contexts and its Jacobians anew at every
plant step.  With glibc's malloc, allocation was about 12 % of a
BallbotRecovery-v0 step (perf).  With tcmalloc (Debian:
libtcmalloc-minimal4) or jemalloc (libjemalloc2) in its place, the env
stepped 20-30 % faster here, and its results are bit for bit the same:
an allocator hands out memory, it does no arithmetic (tests/test_allocator.py
compares whole episodes).

A library can take malloc's place only as a process starts, so this is for
child processes: inside ``preloaded(name)``, processes started with spawn or
exec preload the allocator (through ``LD_PRELOAD``); ``loaded()`` says which
allocator a process runs with.  The ``ballbot`` command restarts itself once
with tcmalloc preloaded where it is installed (``reexec_with``; its pool
workers inherit it); ``BALLBOT_MALLOC=system`` keeps the system's.  (The
first process started that way also starts multiprocessing's resource
tracker, which keeps the allocator for its life: harmless.)  For a process of your own, start it as
``LD_PRELOAD=libtcmalloc_minimal.so.4 ballbot ...``.
"""

import contextlib
import ctypes.util
import os
import sys
import warnings

# name -> the library names ctypes.util.find_library tries, in order
ALLOCATORS = {"system": (), "tcmalloc": ("tcmalloc_minimal", "tcmalloc"),
              "jemalloc": ("jemalloc",)}
DEBIAN_PACKAGES = {"tcmalloc": "libtcmalloc-minimal4", "jemalloc": "libjemalloc2"}


def check_name(name: str) -> None:
    if name not in ALLOCATORS:
        raise ValueError(f"unknown allocator {name!r}: choose one of {', '.join(ALLOCATORS)}")


def find_library(name: str) -> str | None:
    """The shared library of allocator ``name`` that LD_PRELOAD can take, or
    None ("system", not Linux, or not installed)."""
    check_name(name)
    if not sys.platform.startswith("linux"):
        return None
    for lib in ALLOCATORS[name]:
        found = ctypes.util.find_library(lib)
        if found:
            return found
    return None


def _missing_message(name: str) -> str:
    if not sys.platform.startswith("linux"):
        return f"allocator {name!r} is only preloaded on Linux; using the system's malloc"
    return (f"allocator {name!r} not found (Debian/Ubuntu: apt-get install "
            f"{DEBIAN_PACKAGES[name]}); using the system's malloc")


@contextlib.contextmanager
def preloaded(name: str):
    """Processes started inside preload allocator ``name``.  Yields the
    library, or None for "system" or when it is not found (with a
    RuntimeWarning: a speed option should not stop a run)."""
    lib = find_library(name)
    if lib is None:
        if name != "system":
            warnings.warn(_missing_message(name), RuntimeWarning, stacklevel=3)
        yield None
        return
    before = os.environ.get("LD_PRELOAD")
    os.environ["LD_PRELOAD"] = f"{lib}:{before}" if before else lib
    try:
        yield lib
    finally:
        if before is None:
            os.environ.pop("LD_PRELOAD", None)
        else:
            os.environ["LD_PRELOAD"] = before


# A symbol only the allocator exports, looked up in the process's global
# scope (where a preloaded library is, and a library some extension loaded
# later with RTLD_LOCAL is not).
_SIGNATURES = {"tcmalloc": "tc_malloc", "jemalloc": "mallctl"}


def loaded() -> str:
    """"tcmalloc", "jemalloc" or "system": the allocator whose malloc this
    process uses ("system" where it cannot tell, off Linux)."""
    if not sys.platform.startswith("linux"):
        return "system"
    scope = ctypes.CDLL(None)
    for name, symbol in _SIGNATURES.items():
        if hasattr(scope, symbol):
            return name
    return "system"


MALLOC_ENV = "BALLBOT_MALLOC"  # "system" (or another name) for the ballbot command
_REEXEC_MARK = "_BALLBOT_MALLOC_REEXEC"


def reexec_with(name: str, argv: list[str]) -> None:
    """Replaces this process by ``argv`` run with allocator ``name``
    preloaded, unless it already runs with it, the library is not installed,
    or this process is itself such a restart (then it returns)."""
    check_name(name)
    if name == "system" or loaded() == name or os.environ.get(_REEXEC_MARK):
        return
    lib = find_library(name)
    if lib is None:
        return
    env = dict(os.environ)
    before = env.get("LD_PRELOAD")
    env["LD_PRELOAD"] = f"{lib}:{before}" if before else lib
    env[_REEXEC_MARK] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, argv, env)
