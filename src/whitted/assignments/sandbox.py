"""Running student code in a child process: a private folder, limits on the whole process tree, no network.

A :class:`Sandbox` is a folder holding only what its child may see::

    BOX/            root-owned, group = the child's own gid, mode 0750 (no other sandbox can enter)
      control/      runner.py (re-copied and hash-checked before every start), read-only
      pkg/whitted/  the package with the graded functions spliced in: the student's, or stubs
      out/          the child's answers (owned by the child: the only writable places)
      tmp/          its home, temporary and working folder

The job (the inputs, the parsed scenes) reaches the child on a pipe, so no
file of it can be changed between starts; expected answers, reference images
and hidden scenes never enter a sandbox -- the grader compares in its own
process, reading what the child wrote as untrusted data (:func:`read_untrusted`:
no symbolic links, regular files only, size-capped).

The child is ``runner.py`` (see there).  What protects the grader:

* **privilege separation** (when the grader is root): the child's worker
  runs as a dedicated unprivileged uid/gid, one per sandbox, taken from a
  locked pool, so that ``RLIMIT_NPROC`` caps this submission's process tree,
  file permissions keep it out of the staff's files, and every process of
  that uid is killed (``kill(-1)`` as the uid) before results are written;
* **namespaces** (``unshare``, where the machine allows them): no network, a
  private mount table (paths to hide covered by empty mounts, everything but
  ``out/`` and ``tmp/`` read-only), a private pid space;
* **a cgroup v2** per child where the machine offers one: ``memory.max`` and
  ``pids.max`` if those controllers are delegated, ``cgroup.kill`` for the
  whole tree;
* **the watcher** (every mode): wall-clock limits per function (all its
  groups together) and per scene, the memory of all the uid's processes
  together, the bytes written to ``out/`` and ``tmp/`` (and the world-writable
  folders), and the bytes written to file descriptors 1 and 2 (a pipe).

What the machine allows is probed by :mod:`.isolation`; uids, cgroups and
killing are :mod:`.processes`; reading what the child wrote is :mod:`.untrusted`.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from whitted.assignments.processes import WORLD_WRITABLE, CGroup, UidPool, is_root, kill_uid, memory_of_uid, own_tasks, \
    remove_owned
from whitted.assignments.untrusted import (MAX_ENTRIES, MAX_RESULT_BYTES, MAX_STATUS_BYTES, Untrusted, disk_usage,
                                           exists_untrusted, read_untrusted, validate_status)

RUNNER = Path(__file__).with_name("runner.py")
UNSHARE_ROOT = ("--net", "--mount", "--pid", "--fork", "--kill-child", "--mount-proc")
UNSHARE_USER = ("--user", "--map-root-user", *UNSHARE_ROOT)
POLL = 0.02
WATCH_EVERY = 0.1  # seconds between memory and disk checks
STARTUP_SECONDS = 60.0  # the child must start its first item within this (python + numpy on a loaded machine)
EXIT_GRACE = 5.0  # after its last item, the child must be gone within this
FILE_MB = 64  # RLIMIT_FSIZE: the largest file the child may write
PIPE_KEEP = 4000  # bytes of the child's fd 1/2 output kept for messages
SETUP_FAILED = 97


def child_environment(root: Path) -> dict:
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": str(root / "tmp"), "TMPDIR": str(root / "tmp"),
            "LANG": "C.UTF-8", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "NUMEXPR_NUM_THREADS": "1", "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1",
            # the numpy intersectors (the compiled engine's images are the same): no numba compilation, caches or
            # threads inside the limits of a test
            "WHITTED_ENGINE": "numpy", "NUMBA_NUM_THREADS": "1"}


def child_command(namespaces: bool, root: Path) -> list[str]:
    python = [sys.executable, "-I", "-B", str(root / "control" / "runner.py")]
    if namespaces:
        return [shutil.which("unshare") or "unshare", *(UNSHARE_ROOT if is_root() else UNSHARE_USER), *python]
    return python


def python_paths() -> list[str]:
    """What the child's interpreter must read: its prefix and the folders numpy and the like come from."""
    import site

    import numpy as np

    paths = {sys.base_prefix, sys.prefix, str(Path(np.__file__).resolve().parent.parent)}
    try:
        paths |= set(site.getsitepackages())
    except AttributeError:
        pass
    chosen = sorted({str(Path(p).resolve()) for p in paths if Path(p).is_dir()}, key=len)
    out: list[str] = []
    for p in chosen:
        if not any(p == q or p.startswith(q.rstrip("/") + "/") for q in out):
            out.append(p)
    return out


_ADDED_PATHS: list[str] | None = None


def interpreter_added_paths() -> list[str]:
    """The folders the child's interpreter puts on ``sys.path`` beyond its own installation: the entries of
    ``.pth`` files, such as an editable install's source folder.  They are the grader's paths (no student text
    may show them) and may hold another copy of whitted, the reference (the child must not read it).  Asked of
    the interpreter once, started as the child is (``-I``: no PYTHONPATH, no user site)."""
    global _ADDED_PATHS
    if _ADDED_PATHS is None:
        try:
            done = subprocess.run([sys.executable, "-I", "-B", "-c", "import json, sys; print(json.dumps(sys.path))"],
                                  capture_output=True, text=True, timeout=60, check=True)
            entries = [str(p) for p in json.loads(done.stdout.splitlines()[-1])]
        except (OSError, subprocess.SubprocessError, ValueError, IndexError):  # then this process's own path
            entries = list(sys.path)
        own = [Path(p) for p in python_paths()]
        added: set[str] = set()
        for entry in filter(None, entries):
            path = Path(entry).resolve()
            if path.is_dir() and not any(k == path or k in path.parents for k in own):
                added |= {entry, str(path)}  # as written in the .pth file and resolved
        _ADDED_PATHS = sorted(added)
    return _ADDED_PATHS


# ---------------------------------------------------------------------------
# the sandbox
# ---------------------------------------------------------------------------


def make_layout(root: Path, uid: int | None) -> None:
    root.mkdir(mode=0o750)
    for sub in ("control", "pkg", "out", "tmp"):
        (root / sub).mkdir(mode=0o755)
    (root / "control" / ".empty").write_bytes(b"")
    if uid is not None:
        os.chown(root, 0, uid)
        os.chmod(root, 0o750)
        for sub in ("out", "tmp"):
            os.chown(root / sub, uid, uid)
            os.chmod(root / sub, 0o700)


def install_runner(root: Path) -> None:
    """runner.py into control/, re-copied unless it is byte for byte the grader's own."""
    target = root / "control" / "runner.py"
    want = RUNNER.read_bytes()
    try:
        same = target.is_file() and not target.is_symlink() and hashlib.sha256(target.read_bytes()).digest() == \
            hashlib.sha256(want).digest()
    except OSError:
        same = False
    if not same:
        if target.is_symlink() or target.exists():
            target.unlink()
        target.write_bytes(want)
        os.chmod(target, 0o644)


@dataclass
class ItemResult:
    id: str
    status: dict | None = None  # the child's status.json, validated
    problem: str | None = None  # why there is no status: timeout, crash ...
    seconds: float = 0.0
    files: dict = field(default_factory=dict)  # name -> bytes of the result files the grader asked for


class Budget:
    """Wall-clock seconds shared by several items (a function's groups, in one or more children)."""

    def __init__(self, seconds: float):
        self.total = float(seconds)
        self.left = float(seconds)


class Sandbox:
    """One child's private folder and its runs (``isolation``: what :func:`.isolation.probe` found)."""

    def __init__(self, parent: Path, label: str, package_texts: dict, package_dir: Path, isolation,
                 cover: list[str], exclude=()):
        self.isolation = isolation
        self.label = label
        self.cover = list(cover)
        self.uid = UidPool.take() if isolation.uid_drop else None
        self.root = (parent / label).resolve()
        make_layout(self.root, self.uid)
        skip = {p.split("/")[0] for p in exclude}

        def ignore(folder, names):
            rel = Path(folder).resolve().relative_to(package_dir)
            return {n for n in names if n == "__pycache__" or n.endswith(".pyc")
                    or (str(rel) == "." and n in skip) or str(rel / n) in exclude or str(rel / n).removesuffix(".py") in exclude}

        shutil.copytree(package_dir, self.root / "pkg" / "whitted", ignore=ignore)
        for rel, text in package_texts.items():
            (self.root / "pkg" / rel).write_text(text)
        self.line_map: list = []
        self.runs = 0
        self.out_fd = os.open(self.root / "out", os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)

    def cleanup(self) -> None:
        self.kill_all()
        try:
            os.close(self.out_fd)
        except OSError:
            pass
        shutil.rmtree(self.root, ignore_errors=True)
        if self.uid is not None:
            for top in WORLD_WRITABLE:  # what the child left in the shared temporary folders
                remove_owned(Path(top), self.uid)
            UidPool.give_back(self.uid)
            self.uid = None

    def kill_all(self) -> bool:
        """No process of this sandbox left (True), before results are written."""
        if self.uid is not None:
            return kill_uid(self.uid)
        return True

    def run(self, items: list[dict], limits: dict, item_seconds: list[float] | None = None, budget: Budget | None = None,
            files: dict | None = None, cancel: threading.Event | None = None) -> list[ItemResult]:
        """Run the items (each a dict for the runner with a unique "id"); one ItemResult each, in order.

        Each item has its own limit (``item_seconds``) or they share ``budget``
        (a function's groups).  After a crash the child is restarted for the
        items that follow; when the time is up, the rest are not run.
        ``files(item_id, status) -> [relpath]`` names the result files to read."""
        results: dict[str, ItemResult] = {}
        pending = list(range(len(items)))
        while pending:
            if budget is not None and budget.left <= 0:
                for i in pending:
                    results[items[i]["id"]] = ItemResult(items[i]["id"], problem=(
                        "not run: an earlier group of this test timed out (the time limit is for all the "
                        "function's groups together)"))
                break
            batch = [items[i] for i in pending]
            seconds = [item_seconds[i] for i in pending] if item_seconds else None
            stopped = self._start(batch, limits, seconds, budget, results, files, cancel)
            if stopped is None:
                for i in pending:
                    results.setdefault(items[i]["id"], ItemResult(items[i]["id"], problem="not run: the test process ended early"))
                break
            index = next(i for i in pending if items[i]["id"] == stopped)
            pending = [i for i in pending if i > index and items[i]["id"] not in results]
            if cancel is not None and cancel.is_set():
                break
        for item in items:
            results.setdefault(item["id"], ItemResult(item["id"], problem="cancelled"))
        return [results[item["id"]] for item in items]

    def _job(self, batch, limits, allowance) -> dict:
        out = self.root / "out"
        return {"out": str(out), "pkg": str(self.root / "pkg"), "work": str(self.root / "tmp"), "items": batch,
                "line_map": self.line_map,
                "limits": {"memory_mb": limits["memory_mb"], "cpu_seconds": allowance + 5,
                           "file_mb": min(FILE_MB, int(limits.get("disk_mb", 200))),
                           "output_bytes": int(limits["output_kb"] * 1024),
                           "processes": int(limits.get("processes", 16)) if self.uid is not None
                           else own_tasks() + int(limits.get("processes", 16))},
                "sandbox": {"root": str(self.root), "cover": self.cover, "namespaces": self.isolation.mode == "namespaces",
                            "uid": self.uid, "user_namespace": self.isolation.user_namespace, "strict": True,
                            "keep": python_paths(),
                            "cgroup": None}}

    def _start(self, batch, limits, seconds, budget, results, files, cancel):
        """One start of the child for ``batch``; fills ``results``.  Returns the id it stopped in (timeout or
        crash: the items after it are run again), or None when it got through (or could not start)."""
        install_runner(self.root)  # the child can never write control/, but check before every start anyway
        for entry in os.listdir(self.out_fd):  # a fresh out/ (rmtree never follows links)
            path = self.root / "out" / entry
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)
        allowance = budget.left if budget is not None else sum(seconds)
        cgroup = CGroup(self.label, limits) if self.uid is not None else None
        job = self._job(batch, limits, allowance)
        if cgroup is not None and cgroup.path is not None:
            job["sandbox"]["cgroup"] = str(cgroup.path)
        self.runs += 1
        watcher = _Watcher(self, limits)
        proc = subprocess.Popen(child_command(self.isolation.mode == "namespaces", self.root), cwd=self.root / "tmp",
                                env=child_environment(self.root), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, start_new_session=True)
        pipe = _PipeReader(proc.stdout, int(limits["output_kb"] * 1024) * max(1, len(batch)) + 64 * 1024)
        threading.Thread(target=_feed, args=(proc.stdin, pickle.dumps(job)), daemon=True).start()

        def kill():
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            if cgroup is not None:
                cgroup.kill()
            self.kill_all()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
            pipe.join(2.0)

        launched = time.monotonic()
        deadline = launched + STARTUP_SECONDS + allowance + EXIT_GRACE
        started: dict[str, float] = {}
        current = None
        last_done = None
        try:
            while True:
                exited = proc.poll() is not None
                now = time.monotonic()
                finished_now = []  # the items whose answers this look found
                for k, item in enumerate(batch):
                    iid = item["id"]
                    if iid in results:
                        continue
                    if iid not in started and exists_untrusted(self.out_fd, f"{iid}/started.json"):
                        started[iid] = now
                        current = iid
                    if iid in started and exists_untrusted(self.out_fd, f"{iid}/status.json"):
                        results[iid] = self._collect(iid, now - started[iid], files)
                        finished_now.append(iid)
                        if budget is not None:
                            budget.left -= now - started[iid]
                        last_done = now
                        if current == iid:
                            current = None
                if current is not None:
                    limit = budget.left if budget is not None else seconds[[it["id"] for it in batch].index(current)]
                    if now - started[current] > limit:
                        kill()
                        total = budget.total if budget is not None else limit
                        results[current] = ItemResult(current, problem=(
                            f"timed out: stopped after {total:g} s (an endless loop, or far too slow?)"),
                            seconds=now - started[current])
                        if budget is not None:
                            budget.left = 0.0
                        return current
                problem = watcher.check(now)
                flooded = not problem and pipe.over
                if flooded:
                    problem = (f"wrote more than {pipe.cap // 1024} KB to its standard output or error (file "
                               "descriptors 1 and 2, e.g. os.write); the test process was stopped")
                if now > deadline:
                    problem = "timed out: the test process did not finish in time"
                    if budget is not None:
                        budget.left = 0.0
                if problem:  # the item running (or next) fails with it; the child is gone
                    kill()
                    stuck = current or next((it["id"] for it in batch if it["id"] not in results), None)
                    if flooded and finished_now:
                        # the output was written before the last answer this look found: a child cannot
                        # finish an item while its output waits in the pipe, so it is that item's (not
                        # the next one's, whatever its answer says)
                        stuck = finished_now[-1]
                    if stuck is not None:
                        took = results[stuck].seconds if stuck in results else now - started.get(stuck, now)
                        results[stuck] = ItemResult(stuck, problem=problem, seconds=took)
                    return stuck
                if all(it["id"] in results for it in batch) and last_done is not None and now - last_done > EXIT_GRACE:
                    kill()  # every answer is in, but something of the child lingers
                    return None
                if not started and not exited and now - launched > STARTUP_SECONDS:
                    kill()
                    for item in batch:
                        results[item["id"]] = ItemResult(item["id"], problem=(
                            f"the test process did not start within {STARTUP_SECONDS:g} s"))
                    return None
                if cancel is not None and cancel.is_set():
                    kill()
                    return None
                if exited:
                    break
                time.sleep(POLL)
        except BaseException:
            kill()
            raise
        finally:
            if proc.poll() is None:
                kill()
            self.kill_all()
            if cgroup is not None:
                cgroup.remove()
        pipe.join(2.0)
        code = proc.returncode
        if code == SETUP_FAILED or (not started and code != 0):
            text = pipe.text.strip().splitlines()
            why = next((line for line in reversed(text) if "set-up failed" in line), text[-1] if text else f"status {code}")
            for item in batch:
                results.setdefault(item["id"], ItemResult(item["id"], problem=(
                    "the test process did not start" + (f": {why}" if why else ""))))
            return None
        dead_in = next((it["id"] for it in batch if it["id"] in started and it["id"] not in results), None)
        if dead_in is None:  # gone between items (os._exit after an answer?): start again after the last answer
            answered = [it["id"] for it in batch if it["id"] in results]
            return answered[-1] if answered and len(answered) < len(batch) else None
        results[dead_in] = ItemResult(dead_in, problem=crash_message(code, self._runner_error()),
                                      seconds=time.monotonic() - started[dead_in])
        return dead_in

    def _runner_error(self) -> str:
        try:
            text = read_untrusted(self.out_fd, "_runner_error.txt", 64 * 1024).decode(errors="replace")
        except (OSError, Untrusted):
            return ""
        lines = text.strip().splitlines()
        return lines[-1][:300] if lines else ""

    def _collect(self, iid: str, seconds: float, files) -> ItemResult:
        try:
            status = validate_status(json.loads(read_untrusted(self.out_fd, f"{iid}/status.json", MAX_STATUS_BYTES)))
        except (OSError, ValueError, RecursionError, Untrusted) as exc:  # RecursionError: JSON nested too deep
            return ItemResult(iid, problem=f"its status could not be used ({type(exc).__name__}: {str(exc)[:200]})",
                              seconds=seconds)
        result = ItemResult(iid, status=status, seconds=seconds)
        for rel in (files(iid, status) if files else []):
            try:
                result.files[rel] = read_untrusted(self.out_fd, f"{iid}/{rel}", MAX_RESULT_BYTES)
            except (OSError, Untrusted) as exc:
                result.files[rel] = exc if isinstance(exc, Untrusted) else Untrusted(f"{rel}: {exc.strerror or exc}")
        return result


def _feed(stream, data: bytes) -> None:
    """The job into the child's standard input (in a thread: a child that never reads cannot block the grader)."""
    try:
        stream.write(data)
        stream.close()
    except (OSError, ValueError):
        pass


class _PipeReader:
    """The child's file descriptors 1 and 2: counted (all of it), the start kept, never blocking the grader."""

    def __init__(self, stream, cap: int):
        self.stream, self.cap = stream, cap
        self.count, self.kept = 0, bytearray()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        try:
            while True:
                chunk = self.stream.read1(65536)
                if not chunk:
                    break
                self.count += len(chunk)
                if len(self.kept) < PIPE_KEEP:
                    self.kept += chunk[: PIPE_KEEP - len(self.kept)]
        except (OSError, ValueError):
            pass

    @property
    def over(self) -> bool:
        return self.count > self.cap

    @property
    def text(self) -> str:
        return self.kept.decode(errors="replace")

    def join(self, seconds: float) -> None:
        self.thread.join(seconds)
        if self.thread.is_alive():  # a grandchild still holds the pipe: stop reading it
            try:
                self.stream.close()
            except OSError:
                pass


class _Watcher:
    """Limits on the whole tree, checked while the child runs: memory of all the uid's processes, disk."""

    def __init__(self, box: Sandbox, limits: dict):
        self.box = box
        self.memory = int(limits["memory_mb"]) * 1024 * 1024
        self.disk = int(limits.get("disk_mb", 200)) * 1024 * 1024
        self.next = 0.0

    def check(self, now: float) -> str | None:
        if now < self.next:
            return None
        self.next = now + WATCH_EVERY
        uid = self.box.uid
        if uid is not None:
            _, rss = memory_of_uid(uid)
            if rss > self.memory:
                return (f"killed: its processes used {rss >> 20} MB of memory together, more than the "
                        f"{self.memory >> 20} MB allowed")
        used, entries = 0, 0
        for sub in ("out", "tmp"):
            b, n = disk_usage(self.box.root / sub)
            used, entries = used + b, entries + n
        if uid is not None:
            for top in WORLD_WRITABLE:
                if os.path.isdir(top):
                    b, n = disk_usage(Path(top), owner=uid, cap=MAX_ENTRIES)
                    used, entries = used + b, entries + n
        if used > self.disk:
            return f"killed: it wrote {used >> 20} MB of files, more than the {self.disk >> 20} MB allowed"
        if entries > MAX_ENTRIES:
            return f"killed: it made more than {MAX_ENTRIES} files"
        return None


def crash_message(returncode, runner_error: str = "") -> str:
    if runner_error:
        return f"the test process failed: {runner_error}"
    sig = returncode - 128 if isinstance(returncode, int) and returncode > 128 else (
        -returncode if isinstance(returncode, int) and returncode < 0 else None)
    name = None
    if sig:
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
    if name == "SIGXFSZ":
        return "crashed: it wrote more than the file size limit (printing megabytes?)"
    if name == "SIGXCPU":
        return "stopped: CPU time limit reached"
    if name == "SIGKILL":
        return "killed (SIGKILL: out of memory, or too many processes?)"
    if name:
        return f"crashed: the process was killed by {name}"
    return f"the process exited (status {returncode}) in the middle of the test (os._exit, or a crash in native code)"


def default_workers() -> int:
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(4, cpus))
