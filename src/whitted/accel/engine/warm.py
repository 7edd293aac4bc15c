"""Imported by the render's forkserver, so that every worker process forked
from it starts with numba and the engine imported (see trace/render.py).

The server does not load the compiled kernels.  Loading a parallel kernel
starts numba's threading layer, and of its layers only numba's own
``workqueue`` survives a fork; that one hands each walk to a thread of its
pool and waits, and two workers on two cores then got 1.52-1.70x of one
worker (pinned to their cores; unpinned 1.40-1.45x), against 1.62-1.74x with
the ``omp`` layer, whose walk with one thread runs on the calling thread.  So
each worker loads the kernels itself when it starts (``load_kernels``, about
0.2 s from the cache), and chooses its layer then."""

from whitted import kernels

if kernels.AVAILABLE:
    import numba  # noqa: F401

    import whitted.accel.engine.walk  # noqa: F401 -- its imports, not its kernels
