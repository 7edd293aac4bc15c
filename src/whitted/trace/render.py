"""The lecture's top-level routine: "for (each pixel P of the virtual screen)
color of P = rayTracer(positionEye, d, maxDepth)".

The pixels' rays come from an antialiasing pattern (``whitted.sampling``;
pixel centres by default); they are traced in bundles of ``RAYS_PER_BUNDLE``
consecutive rays (tiles of image rows), each bundle's eye rays made by the
camera where the bundle is traced, and reduced into pixels by the pattern.
Several bundles go at once: in threads of this process (:func:`bundle_threads`:
numpy's loops and the compiled walk run without Python's lock), or in worker
processes when ``workers > 1``.  A ray's colour does not depend on the bundle
it travels in, so any number of threads or workers gives the same bytes.  The
worker processes stay from one render to the next (:func:`worker_pool`); each
render hands them its own prepared scene.
"""

from __future__ import annotations

import copy
import multiprocessing
import os
import pickle
import shutil
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import numpy as np

from whitted import kernels
from whitted.camera import primary_rays
from whitted.sampling import Antialiasing, make_pattern
from whitted.sampling.keys import eye_ray_keys, index_keys
from whitted.sampling.patterns import SamplePattern
from whitted.scene.model import Scene
from whitted.stats import Stats
from whitted.trace.recorder import NO_RECORDER
from whitted.trace.tracer import TraceContext, trace_eye_rays

RAYS_PER_BUNDLE = 1 << 15  # fewer rays than this are traced in this process, whatever --workers says
BUNDLES_PER_WORKER = 8  # with several workers: this many bundles each, so none waits long for the last
# (a bundle's cost varies 2.5x across an image; on two workers 8 each gave 1.5-1.7x one worker, 4 each 1.35-1.46x)
BUNDLES_PER_THREAD = 4  # the same for threads in one process, where fewer, bigger bundles were faster
MIN_BUNDLE = 1024  # either way of at least this many rays (a bundle's fixed cost: a few dozen numpy calls per level)
THREAD_BUNDLE = 1 << 14  # a bundle traced beside others in threads has at least this many rays: a smaller
# one spends more of its time in Python itself, which runs one thread at a time (below threads x this many
# eye rays, 2^15 on two cores, one bundle walks its rays on all cores instead: 160x120 and 200x200 were
# faster so on two cores, 320x240 the same)
# what the worker server imports once, so that every worker forked from it starts with it: the main
# module (the default's), the tracer, numba and the engine (not its kernels, which each worker loads
# when it starts: see accel/engine/warm.py)
WORKER_PRELOAD = ["__main__", "whitted.trace.render", "whitted.accel.engine.warm"]

class KeptPool(NamedTuple):
    """The kept workers (:func:`worker_pool`): made by process ``pid`` (a forked child makes its own)."""

    pid: int
    workers: int
    pool: ProcessPoolExecutor
    starter: threading.Thread  # starts the processes (alive until they are up)


INLINE_SCENE_BYTES = 1 << 20  # a prepared scene up to this size travels with each bundle, a bigger one in a file
_worker_ctx: tuple | None = None  # (render token, prepared scene), in a worker process
_pool: KeptPool | None = None  # the workers of the process that renders
_renders = 0  # renders with workers so far in this process: the scenes' tokens


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def worker_context():
    """How worker processes start: from a clean server process ("forkserver"),
    not by forking this one, which may hold threads (OpenMP, BLAS) a fork
    would break.  The server imports the tracer and the engine once
    (:data:`WORKER_PRELOAD`), so its workers start with them (and load the
    compiled kernels themselves, :func:`_init_worker`); it is started by the
    first call, and works on that while this process goes on (call it early)."""
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    mp_context = multiprocessing.get_context(method)
    if method == "forkserver":
        from multiprocessing import forkserver

        mp_context.set_forkserver_preload(WORKER_PRELOAD)
        forkserver.ensure_running()  # returns at once; the server imports in the background
    return mp_context


def _trace_bundle(ctx: TraceContext, rays: tuple) -> np.ndarray:
    """The colours of a bundle's eye rays: ``rays`` is (origins, directions, keys), or (film
    positions,), whose rays the camera makes here, where the bundle is traced (in a worker, say)."""
    start = time.perf_counter()
    if len(rays) == 1:  # "d = unit vector from positionEye toward the center point of P"
        (film_xy,) = rays
        s = ctx.settings
        rays = (*primary_rays(ctx.scene.camera, s.width, s.height, film_xy), eye_ray_keys(film_xy))
    origins, directions, keys = rays
    colours = trace_eye_rays(ctx, origins, directions, keys=keys)
    ctx.stats.busy_seconds += time.perf_counter() - start
    return colours


def _init_worker(threads: int) -> None:
    kernels.set_threads(threads)  # the compiled engine's threads: the cores shared out, no oversubscription
    from whitted.accel.engine import load_kernels

    try:
        load_kernels()  # here, not in the worker server: see accel/engine/warm.py
    except Exception:  # noqa: BLE001 -- numba failing here: the bundles say so, or take the numpy path
        pass


def _worker_bundle(token: tuple[int, int], scene: bytes | SceneFile, rays: tuple) -> tuple[np.ndarray, Stats]:
    """A bundle in a worker: the prepared scene of render ``token`` -- unpickled from ``scene``
    (its bytes, or a :class:`SceneFile`) on the worker's first bundle of that render, then kept."""
    global _worker_ctx
    if _worker_ctx is None or _worker_ctx[0] != token:
        _worker_ctx = None  # the last render's scene goes before this one's arrives
        _worker_ctx = (token, pickle.loads(scene) if isinstance(scene, bytes) else scene.load())
    ctx = _worker_ctx[1]
    ctx.stats = Stats(compare_feelers=ctx.stats.compare_feelers)
    return _trace_bundle(ctx, rays), ctx.stats


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """This process's worker processes, kept from one render to the next: a
    second render (a notebook's, a benchmark's, the lectures') finds them
    started, their tracer imported and their memory grown.  Made again when
    the number of workers changes or a worker died; new workers start in a
    thread (:func:`workers_starting`), so the caller goes on meanwhile."""
    global _pool
    if _pool is not None and (_pool.pid, _pool.workers) == (os.getpid(), workers):
        return _pool.pool
    if _pool is not None and _pool.pid == os.getpid():
        _pool.pool.shutdown(wait=False, cancel_futures=True)
    pool = ProcessPoolExecutor(workers, mp_context=worker_context(), initializer=_init_worker,
                               initargs=(max(1, default_workers() // workers),))
    starter = threading.Thread(target=_start_workers, args=(pool, workers), name="whitted-workers", daemon=True)
    starter.start()
    _pool = KeptPool(os.getpid(), workers, pool, starter)
    return pool


def _start_workers(pool: ProcessPoolExecutor, workers: int) -> None:
    """Start the pool's processes, one per submit: the first waits for the worker
    server (its imports and kernels, about a second), which forks them."""
    try:
        list(pool.map(int, range(workers)))  # a no-op task per process, each waited for
    except Exception:  # noqa: BLE001 -- a broken pool: the render's own submit says so
        pass


def workers_starting() -> bool:
    """Are the kept workers still starting (see :func:`worker_pool`)?"""
    return _pool is not None and _pool.pid == os.getpid() and _pool.starter.is_alive()


class SceneFile(NamedTuple):
    """A prepared scene too big to travel with each bundle, in a file (``path``): its pickle
    without the arrays' data at ``head`` (offset, length), each array's bytes at its (offset,
    length) in ``spans`` (pickle protocol 5's out-of-band buffers).  A worker maps the file and
    the arrays view the mapping (copy on write): no copy, no parse, pages shared between workers."""

    path: str
    head: tuple[int, int]
    spans: tuple[tuple[int, int], ...]

    def load(self) -> TraceContext:
        import mmap

        with open(self.path, "rb") as f:
            if os.name == "posix":  # a mapped file may be removed (the render ends) while mapped
                data = memoryview(mmap.mmap(f.fileno(), 0, flags=mmap.MAP_PRIVATE,
                                            prot=mmap.PROT_READ | mmap.PROT_WRITE))
            else:  # elsewhere it could not: read it
                data = memoryview(bytearray(f.read()))
        start, length = self.head
        return pickle.loads(data[start:start + length], buffers=[data[a:a + n] for a, n in self.spans])


def _scene_folder() -> str | None:
    """Where a big scene's file goes: a memory-backed folder where there is one (Linux's /dev/shm)."""
    shm = "/dev/shm"
    return shm if os.path.isdir(shm) and os.access(shm, os.W_OK | os.X_OK) else None


def _write_scene_file(folder: str, head: bytes, buffers: list) -> SceneFile:
    path = Path(folder, "scene.data")
    spans, offset = [], len(head)
    with open(path, "wb") as f:
        f.write(head)
        for buffer in buffers:
            raw = buffer.raw()
            offset += -offset % 64  # each array 64-byte aligned, as numpy and the kernels like it
            f.seek(offset)
            f.write(raw)
            spans.append((offset, raw.nbytes))
            offset += raw.nbytes
    return SceneFile(str(path), (0, len(head)), tuple(spans))


@contextmanager
def scene_for_workers(ctx: TraceContext):
    """The prepared scene as the workers get it: its pickled bytes, sent with each bundle when
    small; else a :class:`SceneFile`, which each worker maps once."""
    buffers: list[pickle.PickleBuffer] = []
    head = pickle.dumps(ctx, protocol=5, buffer_callback=buffers.append)
    folder = scene = None
    if len(head) + sum(b.raw().nbytes for b in buffers) > INLINE_SCENE_BYTES:
        # in memory first; where that is full (a container's small /dev/shm), the temporary folder;
        # where neither can be written, the bytes travel with each bundle
        for where in dict.fromkeys([_scene_folder(), None]):
            try:
                folder = tempfile.mkdtemp(prefix="whitted-scene-", dir=where)
                scene = _write_scene_file(folder, head, buffers)
                break
            except OSError:
                if folder is not None:
                    shutil.rmtree(folder, ignore_errors=True)
                folder = None
    try:
        yield scene if scene is not None else pickle.dumps(ctx, protocol=pickle.HIGHEST_PROTOCOL)
    finally:
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)


def _in_workers(ctx: TraceContext, workers: int, bundles: list[tuple[int, int]], rays):
    """Trace the bundles in the worker processes (``rays(a, b)``: what :func:`_trace_bundle` takes
    for rays a..b-1): yields ((a, b), (colours, counts)) as they finish (counts None for a bundle
    this process traced itself, into ``ctx.stats``)."""
    global _pool, _renders
    _renders += 1
    token = (os.getpid(), _renders)  # the workers keep the prepared scene of this render, by its token
    futures: dict = {}
    pool = None
    with scene_for_workers(ctx) as scene:
        try:
            pool = worker_pool(workers)
            rest = list(bundles)
            while rest and workers_starting():  # meanwhile this process traces the last bundles itself
                a, b = rest.pop()
                yield (a, b), (_trace_bundle(ctx, rays(a, b)), None)
            for attempt in (1, 2):
                pool = worker_pool(workers)
                try:
                    futures = {pool.submit(_worker_bundle, token, scene, rays(a, b)): (a, b) for a, b in rest}
                    break
                except (BrokenProcessPool, RuntimeError):  # a worker of an earlier render died, or the
                    # pool was shut down: new workers, once
                    _pool = None
                    if attempt == 2:
                        raise
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BrokenProcessPool:  # a worker died: new workers next time
            _pool = None
            raise
        except BaseException as exc:  # a bundle's error, or Ctrl-C: the bundles not started are dropped
            for future in futures:
                future.cancel()
            if not isinstance(exc, Exception) and pool is not None:  # interrupted: the running bundles stop too
                _pool = None
                pool.shutdown(wait=False, cancel_futures=True)
            raise


def trace_rays(ctx: TraceContext, origins: np.ndarray, directions: np.ndarray, progress: bool = False,
               workers: int = 1, keys: np.ndarray | None = None) -> np.ndarray:
    """Radiance (N, 3) of eye rays, traced with ``max_depth`` in bundles.
    ``keys`` name the rays by integers (:func:`whitted.sampling.keys.eye_ray_keys`
    of their film positions; by default their place in the list)."""
    keys = index_keys(len(origins)) if keys is None else keys
    return _in_bundles(ctx, len(origins), lambda a, b: (origins[a:b], directions[a:b], keys[a:b]), progress, workers)


def trace_film(ctx: TraceContext, film_xy: np.ndarray, progress: bool = False, workers: int = 1) -> np.ndarray:
    """Radiance (N, 3) of the eye rays through film positions (N, 2): the pixels' rays, each bundle's
    made by the camera where the bundle is traced (so the workers make theirs side by side)."""
    return _in_bundles(ctx, len(film_xy), lambda a, b: (film_xy[a:b],), progress, workers)


def _in_bundles(ctx: TraceContext, n: int, rays, progress: bool, workers: int) -> np.ndarray:
    """Rays 0..n-1 in bundles of consecutive rays (``rays(a, b)``: bundle a..b-1, for
    :func:`_trace_bundle`), in this process or the workers; their colours (n, 3).  In a
    process, several bundles at once, one per thread, where :func:`bundle_threads` allows."""
    out = np.empty((n, 3))
    threads = bundle_threads(ctx) if workers <= 1 else 1
    size = RAYS_PER_BUNDLE
    if workers > 1 and n > size:  # several bundles: smaller ones, so the workers finish together
        size = min(size, max(MIN_BUNDLE, -(-n // (workers * BUNDLES_PER_WORKER))))
    elif threads > 1 and n >= threads * THREAD_BUNDLE:  # the same for threads: equal bundles, none below
        each = min(BUNDLES_PER_THREAD, n // (threads * THREAD_BUNDLE))  # THREAD_BUNDLE rays
        size = min(size, -(-n // (threads * each)))
    bundles = [(start, min(n, start + size)) for start in range(0, n, size)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc="render", unit="ray", unit_scale=True, delay=1.0, leave=False)
    start_time = time.perf_counter()
    workers = min(workers, len(bundles))
    if workers > 1:
        traced = _in_workers(ctx, workers, bundles, rays)
    elif threads > 1 and len(bundles) > 1:
        traced = _in_threads(ctx, threads, bundles, rays)
    else:  # bundles of rays, not single rays
        traced = (((a, b), (_trace_bundle(ctx, rays(a, b)), None)) for a, b in bundles)
    for (a, b), (colours, stats) in traced:
        out[a:b] = colours
        if stats is not None:
            ctx.stats.merge(stats)
        if bar is not None:
            bar.update(b - a)
    if bar is not None:
        bar.close()
    ctx.stats.total_seconds += time.perf_counter() - start_time
    return out


def bundle_threads(ctx: TraceContext) -> int:
    """How many bundles this process may trace at once, one per thread: numpy's loops and the
    compiled walk run without Python's lock, so the threads share the cores.  As many as the
    compiled kernels' threads (the process's share of the cores), when the intersector says its
    queries may run side by side (``concurrent``: the compiled engines, brute force; not a
    wrapper, such as the instances' resolver, which keeps state per query); one while a recorder
    (explain) or per-ray test counts listen, which follow the rays in order."""
    concurrent = getattr(type(ctx.intersector), "concurrent", False)  # the class's word: a wrapper's
    # attribute lookups may reach the object it wraps
    if not concurrent or not ctx.intersector.concurrent:
        return 1
    if ctx.recorder is not NO_RECORDER or ctx.stats.tests_per_ray is not None:
        return 1
    return kernels.threads()


def _in_threads(ctx: TraceContext, threads: int, bundles: list[tuple[int, int]], rays):
    """Trace the bundles in ``threads`` threads of this process, each with its own statistics and
    the compiled walk on that thread alone: yields ((a, b), (colours, counts)) in order."""
    def one(bundle: tuple[int, int]):
        kernels.set_threads(1)  # numba's setting is per thread: this bundle's walk on this thread
        here = copy.copy(ctx)
        here.stats = Stats(compare_feelers=ctx.stats.compare_feelers)
        return bundle, (_trace_bundle(here, rays(*bundle)), here.stats)

    with ThreadPoolExecutor(threads, thread_name_prefix="whitted-bundle") as pool:
        try:
            yield from pool.map(one, bundles)
        except BaseException:  # a bundle's error, or Ctrl-C: the bundles not started are dropped
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def pattern_rays(scene: Scene, pattern: SamplePattern) -> tuple[np.ndarray, np.ndarray]:
    """The eye rays of a sample pattern."""
    return primary_rays(scene.camera, pattern.width, pattern.height, pattern.film_xy)


def render_samples(scene: Scene, aa: Antialiasing | None = None, stats: Stats | None = None,
                   progress: bool = False, workers: int = 1,
                   pattern: SamplePattern | None = None) -> tuple[SamplePattern, np.ndarray]:
    """The sample pattern (``pattern``, or the one ``aa`` makes) and the
    radiance of each of its rays."""
    s = scene.settings
    if workers > 1 and s.width * s.height > RAYS_PER_BUNDLE:  # more than one bundle: the workers will be used
        worker_pool(workers)  # they start while this process prepares the scene
    ctx = TraceContext(scene, stats)

    def trace(film_xy: np.ndarray) -> np.ndarray:
        return trace_film(ctx, film_xy, progress, workers)

    if pattern is not None:
        return pattern, trace(pattern.film_xy)
    return make_pattern(aa or Antialiasing(), s.width, s.height, trace)


def render(scene: Scene, pattern: SamplePattern | None = None, stats: Stats | None = None,
           progress: bool = False, workers: int = 1, aa: Antialiasing | None = None) -> np.ndarray:
    """Render the scene: a linear float image (height, width, 3), through
    the given sample pattern or antialiasing (pixel centres by default)."""
    pattern, radiance = render_samples(scene, aa, stats, progress, workers, pattern)
    return pattern.reduce(radiance)
