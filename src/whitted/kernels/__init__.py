"""Compiling the tracer's own routines with numba (a JIT for numpy code), when it is installed.

The intersection routines of :mod:`whitted.geometry` are written once, in
numpy, on arrays of (ray, primitive) pairs.  Decorated with :func:`jitable`
they also compile, unchanged, for *one* pair: numba is told (in
:mod:`whitted.kernels.vectors`) how the few vector helpers they use --
``dot``, ``cross``, ``-`` on 3-vectors -- work on a 3-tuple of floats instead
of an (M, 3) array, and ``np.where``, ``np.sqrt``, ``&`` on scalars mean what
they mean element by element.  The compiled engine
(:mod:`whitted.accel.engine`) calls them per ray from its BVH walk; the numpy
tracer calls the very same functions on arrays.  One source per formula.

Without numba (an unsupported platform), :func:`jitable` leaves a function
as it is, :data:`AVAILABLE` is False and everything runs on the numpy path,
with the same images; ``WHITTED_ENGINE=numpy`` asks for the numpy path too.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

AVAILABLE = False
REASON = ""  # why the compiled engine is not available, for the one-line notice

if os.environ.get("WHITTED_ENGINE", "").strip().lower() == "numpy":
    REASON = "WHITTED_ENGINE=numpy"  # asked for at start-up: numba is not even imported (the graders' sandboxes)
else:
    try:
        import numba  # noqa: F401
        from numba.extending import register_jitable
    except Exception as exc:  # noqa: BLE001 -- ImportError, or a broken install (llvmlite)
        REASON = f"numba is not importable ({type(exc).__name__}: {exc})"
    else:
        AVAILABLE = True


def wanted() -> str:
    """Why the compiled engine is not to be used ("" when it is): numba
    missing, or ``WHITTED_ENGINE=numpy`` in the environment (read at each call)."""
    if os.environ.get("WHITTED_ENGINE", "").strip().lower() == "numpy":
        return "WHITTED_ENGINE=numpy"
    return REASON


def jitable(fn):
    """Mark a numpy routine as compilable per pair by numba; the function itself is returned.

    Marked functions carry ``__jitable__ = True``: the engine compiles only
    those, so a routine replaced by a student's version (which does not carry
    the mark unless the student asks for it) sends the tracer down the numpy
    path, which calls it."""
    fn.__jitable__ = True
    if AVAILABLE:
        return register_jitable(fn)
    return fn


if AVAILABLE:
    from whitted.kernels import vectors  # noqa: E402,F401  (teaches numba the vector helpers on 3-tuples)

_noticed = set()


def notice(message: str) -> None:
    """Print a one-line notice to stderr, once per message and process."""
    if message not in _noticed:
        _noticed.add(message)
        print(f"whitted: {message}", file=sys.stderr)


def set_threads(n: int) -> None:
    """Threads the compiled kernels may use in this process (1 in each of several workers)."""
    if AVAILABLE:
        import numba

        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))


def threads() -> int:
    """Threads the compiled kernels use in this process (1 without numba)."""
    if AVAILABLE:
        import numba

        return numba.get_num_threads()
    return 1


def threadsafe_layer() -> bool:
    """May parallel kernels start from several threads at once?  numba's "omp" and "tbb"
    threading layers allow it; its "workqueue" layer aborts the process.  False before any
    parallel kernel has run in this process (the layer is chosen then)."""
    if not AVAILABLE:
        return False
    import numba

    try:
        return numba.threading_layer() in ("omp", "tbb")
    except ValueError:  # no layer chosen yet
        return False


# -- compiling, with a cache that knows what it compiled -----------------------
# numba's own cache checks only the file of the compiled function, not the
# routines it calls; so the kernels are cached in a folder named after a hash of
# every source they may compile (the geometry routines, the vector helpers, the
# engine).  A changed routine -- a student's, say -- gets a fresh compile.
CACHED_SOURCES = ("vector.py", "geometry", "kernels", "accel/engine")
_cache_dir: str | None | bool = False  # False: not decided yet


def _fingerprint() -> str:
    import numba

    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(numba.__version__.encode())
    for rel in CACHED_SOURCES:
        path = root / rel
        for f in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(f.relative_to(root).as_posix().encode())
            digest.update(f.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> str | None:
    """The folder of this source's compiled kernels (None: compile in every process)."""
    global _cache_dir
    if _cache_dir is False:
        base = os.environ.get("WHITTED_CACHE_DIR") or os.path.join(
            os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "whitted", "numba")
        try:
            folder = os.path.join(base, _fingerprint())
            os.makedirs(folder, exist_ok=True)
            probe = os.path.join(folder, f".probe{os.getpid()}")
            with open(probe, "w"):
                pass
            os.remove(probe)
            _cache_dir = folder
        except OSError:
            _cache_dir = None
    return _cache_dir


def compiled(**options):
    """``numba.njit(**options)``, cached in :func:`cache_dir` where it can be."""
    import numba

    def decorate(fn):
        folder = cache_dir()
        if folder is None:
            return numba.njit(**options)(fn)
        before = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = folder  # read when the dispatcher sets up its cache
        try:
            return numba.njit(cache=True, **options)(fn)
        finally:
            numba.config.CACHE_DIR = before

    return decorate
