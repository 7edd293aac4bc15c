"""Running student code in a child process: a private folder, limits, no network, hidden paths covered.

A :class:`Sandbox` is a fresh temporary folder holding only what the child
may see: a copy of the ``whitted`` package with the student's functions
spliced in (``pkg/``), the inputs of its tests (``in/``), scene files
(``work/scenes``), and the folder its results go to (``out/``).  Hidden
tests' expected answers and reference images never enter it; the grader
compares in its own process.

The child is ``runner.py`` (see there), started as::

    unshare --user --map-root-user --net --mount --pid --fork --kill-child --mount-proc \\
        python -I -B runner.py job.json

when :func:`probe` finds that the machine allows it (``mode "namespaces"``),
else directly (``mode "plain"``: limits only, the network not cut).  The
grader enforces each item's wall-clock limit by watching the ``started``
markers and killing the process group; a child that dies (crash, signal,
memory) is restarted for the items after the one it died in.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

RUNNER = Path(__file__).with_name("runner.py")
UNSHARE = ("--user", "--map-root-user", "--net", "--mount", "--pid", "--fork", "--kill-child", "--mount-proc")
UNSHARE_NET_ONLY = ("--user", "--map-root-user", "--net", "--fork", "--kill-child")  # where mounts are refused
POLL = 0.02
STARTUP_SECONDS = 60.0  # the child must start its first item within this (python + numpy on a loaded machine)
FILE_MB = 64  # RLIMIT_FSIZE: the largest file the child may write
MAX_RESULT_BYTES = 48 * 1024 * 1024  # the grader reads no result file larger than this


@dataclass
class Isolation:
    """What the sandbox can enforce on this machine (the report's "sandbox" lines)."""

    mode: str  # "namespaces" (network, mounts, pids), "network" (a network namespace only) or "plain"
    network_cut: bool = False
    hidden: list = field(default_factory=list)  # paths covered by empty mounts
    not_hidden: list = field(default_factory=list)
    read_only: bool = False
    locked: bool = False
    problems: list = field(default_factory=list)
    reason: str = ""  # why namespaces are not used (plain mode)

    def lines(self, limits: dict) -> list[str]:
        out = [f"time limit: {limits['function_seconds']:g} s per function test, {limits['scene_seconds']:g} s per scene "
               "(wall clock; the process group is killed)",
               f"memory limit: {limits['memory_mb']} MB of address space (RLIMIT_AS), CPU time (RLIMIT_CPU), "
               f"files written: {FILE_MB} MB (RLIMIT_FSIZE), no core dumps",
               f"printed output: {limits['output_kb']} KB per test (more fails the test; the rest is cut)"]
        if self.mode == "namespaces":
            out.append("network: cut (a new network namespace: only the loopback interface, down; "
                       "a connection to a port on the grader's loopback was refused)" if self.network_cut
                       else "network: a network namespace was made but the check did not pass")
            out.append("files: the child sees only its sandbox folder writable; the rest of the file system read-only"
                       if self.read_only else "files: some mounts could not be made read-only")
            if self.hidden:
                home = str(Path.home()).rstrip("/") + "/"
                in_home = [p for p in self.hidden if p.startswith(home)]
                shown = [p for p in self.hidden if not p.startswith(home)]
                if in_home:
                    shown.append(f"{len(in_home)} entries of the grader's home folder")
                out.append("hidden from the child (covered by empty mounts): " + ", ".join(shown))
            if self.not_hidden:
                out.append("could not be covered: " + ", ".join(self.not_hidden))
            out.append("mounts locked by a nested user namespace (the child cannot unmount them)" if self.locked
                       else "mounts NOT locked: a determined child could unmount the covers")
        elif self.mode == "network":
            out.append("network: cut (a new network namespace: only the loopback interface, down)")
            out.append("files: hidden tests and references are not in the child's folder, but it runs as the grader's "
                       "user and could read them by absolute path (no mount namespace here)")
        else:
            out.append(f"network: NOT cut ({self.reason or 'namespaces are not available'}); the child could reach the network")
            out.append("files: hidden tests and references are not in the child's folder, but it runs as the grader's "
                       "user and could read them by absolute path, and write wherever the grader may")
        out += [f"note: {p}" for p in self.problems]
        return out

    def to_dict(self) -> dict:
        return dict(self.__dict__)


_PROBED: dict = {}


def _environment(root: Path) -> dict:
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": str(root / "work"), "TMPDIR": str(root / "tmp"),
            "LANG": "C.UTF-8", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "NUMEXPR_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def _command(mode: str, root: Path) -> list[str]:
    python = [sys.executable, "-I", "-B", str(root / "runner.py"), str(root / "job.json")]
    if mode == "namespaces":
        return [shutil.which("unshare") or "unshare", *UNSHARE, *python]
    if mode == "network":
        return [shutil.which("unshare") or "unshare", *UNSHARE_NET_ONLY, *python]
    return python


def default_cover(extra=()) -> list[str]:
    """Paths the child must not see: the grader's package and project, the home folder's contents."""
    import whitted

    keep = {Path(p).resolve() for p in (sys.prefix, sys.base_prefix, sys.executable, np.__file__, tempfile.gettempdir())}
    package = Path(whitted.__file__).resolve().parent
    paths = [package]
    project = package.parent.parent
    if package.parent.name == "src" and (project / "pyproject.toml").is_file():
        paths.append(project)
    home = Path.home()
    if home.is_dir() and home != Path("/"):
        try:
            paths += sorted(p for p in home.iterdir() if not p.is_symlink())
        except OSError:
            pass
    paths += [Path(p) for p in extra]

    def needed(p: Path) -> bool:  # never cover the interpreter, numpy or the temp folder
        p = p.resolve()
        return any(k == p or p in k.parents for k in keep)

    chosen = sorted({p.resolve() for p in paths if p.exists() and not needed(p)}, key=lambda p: len(p.parts))
    out: list[Path] = []
    for p in chosen:  # a path inside one already covered is hidden with it
        if not any(q in p.parents for q in out):
            out.append(p)
    return sorted(str(p) for p in out)


def probe(cover: list[str], mode: str = "auto") -> Isolation:
    """Try the namespaces once (about 0.1 s); the answer is kept for the process."""
    key = (mode, tuple(cover))
    if key in _PROBED:
        return _PROBED[key]
    if mode == "plain":
        result = Isolation("plain", reason="plain mode was asked for (--sandbox plain)")
    elif not sys.platform.startswith("linux") or shutil.which("unshare") is None:
        result = Isolation("plain", reason="no `unshare` command on this machine")
    else:
        result = _probe_namespaces(cover, "namespaces")
        if result.mode == "plain":  # mounts refused? a network namespace alone still cuts the network
            alone = _probe_namespaces(cover, "network")
            if alone.mode == "network":
                alone.problems.insert(0, f"no mount namespace ({result.reason})")
                result = alone
    if mode == "namespaces" and result.mode == "plain":
        from whitted.errors import InputError

        raise InputError(f"--sandbox namespaces: not available here ({result.reason})")
    _PROBED[key] = result
    return result


def _probe_namespaces(cover: list[str], tier: str) -> Isolation:
    root = Path(tempfile.mkdtemp(prefix="whitted-probe-"))
    listener = socket.socket()
    try:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        outside = Path(tempfile.mkdtemp(prefix="whitted-probe-outside-"))
        (root / "out").mkdir()
        (root / "work").mkdir()
        (root / "tmp").mkdir()
        shutil.copy(RUNNER, root / "runner.py")
        job = {"probe": True, "out": str(root / "out"),
               "sandbox": {"isolate": tier == "namespaces", "root": str(root), "cover": cover,
                           "probe_port": listener.getsockname()[1], "outside": str(outside)}}
        (root / "job.json").write_text(json.dumps(job))
        try:
            done = subprocess.run(_command(tier, root), cwd=root / "work", env=_environment(root),
                                  stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=30)
        except subprocess.TimeoutExpired:
            return Isolation("plain", reason="the namespace check did not finish in 30 s")
        report_path = root / "out" / "_sandbox.json"
        if done.returncode != 0 or not report_path.is_file():
            why = (done.stderr or done.stdout).strip().splitlines()
            return Isolation("plain", reason=f"unshare failed: {why[-1] if why else f'exit status {done.returncode}'}")
        report = json.loads(report_path.read_text())
        shutil.rmtree(outside, ignore_errors=True)
        net = report.get("network") or {}
        if tier == "network":
            if not net.get("cut"):
                return Isolation("plain", reason=f"the network namespace did not cut the network ({net})")
            return Isolation("network", network_cut=True,
                             problems=["no mount namespace: hidden paths are only absent from the child's folder"])
        iso = Isolation("namespaces", network_cut=bool(net.get("cut")), hidden=report.get("hidden", []),
                        not_hidden=report.get("not_hidden", []), read_only=bool(report.get("read_only")),
                        locked=bool(report.get("locked")), problems=list(report.get("problems", [])))
        leaked = [p for p, listing in (report.get("cover_check") or {}).items() if listing not in ([], "file")]
        if leaked:
            iso.problems.append(f"covered paths still show files: {', '.join(leaked)}")
        if report.get("outside_writable"):
            iso.read_only = False
            iso.problems.append("a folder outside the sandbox was writable")
        if not iso.network_cut:
            iso.problems.append(f"network check: {net}")
        return iso
    finally:
        listener.close()
        shutil.rmtree(root, ignore_errors=True)


@dataclass
class ItemResult:
    id: str
    folder: Path
    status: dict | None = None  # the child's status.json
    problem: str | None = None  # why there is no status: timeout, crash ...
    seconds: float = 0.0


def _count_processes() -> int:
    """Tasks of this user (RLIMIT_NPROC counts them all): the base for the child's process limit."""
    uid, n = os.getuid(), 0
    for entry in os.scandir("/proc") if os.path.isdir("/proc") else []:
        if entry.name.isdigit():
            try:
                if entry.stat().st_uid == uid:
                    n += len(os.listdir(f"/proc/{entry.name}/task"))
            except OSError:
                pass
    return n


class Sandbox:
    """One child's private folder and its runs."""

    def __init__(self, package_dir: Path, isolation: Isolation, cover: list[str], label: str = "child"):
        self.root = Path(tempfile.mkdtemp(prefix=f"whitted-sandbox-{label}-")).resolve()
        self.isolation = isolation
        self.cover = cover
        for sub in ("in", "out", "work", "tmp", "work/scenes"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        shutil.copytree(package_dir, self.root / "pkg" / "whitted",
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        shutil.copy(RUNNER, self.root / "runner.py")
        self.line_map: list = []
        self.runs = 0

    def write_module(self, relpath: str, text: str) -> None:
        (self.root / "pkg" / relpath).write_text(text)

    def add_file(self, relpath: str, source: Path | None = None, data: bytes | None = None) -> Path:
        target = self.root / relpath
        target.parent.mkdir(parents=True, exist_ok=True)
        if source is not None:
            shutil.copy(source, target)
        else:
            target.write_bytes(data or b"")
        return target

    def cleanup(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)

    def run(self, items: list[dict], limits: dict, item_seconds: list[float], stop_after_timeout: bool = False,
            cancel: threading.Event | None = None) -> list[ItemResult]:
        """Run the items (each a dict for the runner with a unique "id"); one ItemResult each, in order.

        After a crash the child is restarted for the items that follow; after
        a timeout too, unless ``stop_after_timeout`` (the rest are then
        reported as not run)."""
        results: dict[str, ItemResult] = {}
        pending = list(range(len(items)))
        processes = limits.get("processes")
        while pending:
            batch = [items[i] for i in pending]
            seconds = [item_seconds[i] for i in pending]
            out = self.root / "out"
            for name in ("_exit.json", "_sandbox.json", "_runner_error.txt"):
                (out / name).unlink(missing_ok=True)
            job = {"out": str(out), "pkg": str(self.root / "pkg"), "work": str(self.root / "work"),
                   "items": batch, "line_map": self.line_map,
                   "limits": {"memory_mb": limits["memory_mb"], "cpu_seconds": sum(seconds) + 5, "file_mb": FILE_MB,
                              "output_bytes": int(limits["output_kb"] * 1024), "processes": processes},
                   "sandbox": {"isolate": self.isolation.mode == "namespaces", "root": str(self.root),
                               "cover": self.cover}}
            (self.root / "job.json").write_text(json.dumps(job))
            self.runs += 1
            done_ids, stopped = self._watch(batch, seconds, results, cancel)
            if stopped is None:  # every item finished (or the child died before the first started)
                pending = [i for i in pending if items[i]["id"] not in results]
                for i in pending:
                    results[items[i]["id"]] = ItemResult(items[i]["id"], out / items[i]["id"],
                                                         problem=self._death_note(before_start=not done_ids))
                break
            index = next(i for i in pending if items[i]["id"] == stopped)
            pending = [i for i in pending if i > index and items[i]["id"] not in results]
            if results[stopped].problem and results[stopped].problem.startswith("timed out") and stop_after_timeout:
                for i in pending:
                    results[items[i]["id"]] = ItemResult(items[i]["id"], out / items[i]["id"],
                                                         problem="not run: an earlier group of this test timed out")
                break
        return [results[item["id"]] for item in items]

    def _death_note(self, before_start: bool) -> str:
        exit_info = self._read_json(self.root / "out" / "_exit.json") or {}
        error = self.root / "out" / "_runner_error.txt"
        if error.is_file():
            return "the test process failed: " + error.read_text()[-600:].strip().splitlines()[-1]
        if before_start:
            launcher = self.root / "out" / "_launcher.txt"
            tail = launcher.read_text()[-400:].strip() if launcher.is_file() else ""
            return "the test process did not start" + (f": {tail}" if tail else "")
        return "not run: the test process ended early" + (f" ({exit_info})" if exit_info else "")

    @staticmethod
    def _read_json(path: Path, limit: int = 1 << 20):
        try:
            if path.stat().st_size > limit:
                return None
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return None

    def _watch(self, batch, seconds, results, cancel):
        """Start the child, enforce the limits; fill ``results``.  Returns (ids finished, id it stopped in or None)."""
        out = self.root / "out"
        launcher = open(out / "_launcher.txt", "w")
        try:
            proc = subprocess.Popen(_command(self.isolation.mode, self.root), cwd=self.root / "work",
                                    env=_environment(self.root), stdin=subprocess.DEVNULL, stdout=launcher,
                                    stderr=launcher, start_new_session=True)
        finally:
            launcher.close()
        launched = time.monotonic()
        started: dict[str, float] = {}
        finished: list[str] = []
        current = None

        def kill():
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            proc.wait()

        try:
            while True:
                exited = proc.poll() is not None
                for item, limit in zip(batch, seconds):
                    iid = item["id"]
                    if iid in results:
                        continue
                    folder = out / iid
                    if iid not in started and (folder / "started.json").exists():
                        started[iid] = time.monotonic()
                        current = iid
                    if (folder / "status.json").exists():
                        status = self._read_json(folder / "status.json")
                        results[iid] = ItemResult(iid, folder, status=status,
                                                  problem=None if status is not None else "its status could not be read",
                                                  seconds=time.monotonic() - started.get(iid, launched))
                        finished.append(iid)
                        if current == iid:
                            current = None
                if current is not None:
                    limit = seconds[[it["id"] for it in batch].index(current)]
                    if time.monotonic() - started[current] > limit:
                        kill()
                        results[current] = ItemResult(current, out / current, problem=(
                            f"timed out: stopped after {limit:g} s (an endless loop, or far too slow?)"),
                            seconds=limit)
                        return finished, current
                elif not exited and not started and time.monotonic() - launched > STARTUP_SECONDS:
                    kill()
                    for item in batch:
                        results[item["id"]] = ItemResult(item["id"], out / item["id"],
                                                         problem=f"the test process did not start within {STARTUP_SECONDS:g} s")
                    return finished, batch[0]["id"]
                if cancel is not None and cancel.is_set():
                    kill()
                    for item in batch:
                        results.setdefault(item["id"], ItemResult(item["id"], out / item["id"], problem="cancelled"))
                    return finished, None
                if exited:
                    break
                time.sleep(POLL)
        except BaseException:
            kill()
            raise
        # the child is gone: an item started but without status is where it died
        dead_in = next((it["id"] for it in batch if it["id"] in started and it["id"] not in results), None)
        if dead_in is None:
            return finished, None
        info = self._read_json(out / "_exit.json") or {}
        results[dead_in] = ItemResult(dead_in, out / dead_in, problem=crash_message(info, proc.returncode),
                                      seconds=time.monotonic() - started[dead_in])
        return finished, dead_in


def crash_message(info: dict, returncode) -> str:
    sig = info.get("signal")
    if sig == "SIGXFSZ":
        return "crashed: it wrote more than the file size limit (printing megabytes?)"
    if sig == "SIGXCPU":
        return "stopped: CPU time limit reached"
    if sig == "SIGKILL":
        return "killed (SIGKILL: out of memory, or too many processes?)"
    if sig:
        return f"crashed: the process was killed by {sig}"
    code = info.get("exit_code", returncode)
    return f"the process exited (status {code}) in the middle of the test (os._exit, or a crash in native code)"


def load_result_array(path: Path) -> np.ndarray:
    """A result array written by the child: size-checked, never unpickled."""
    if path.stat().st_size > MAX_RESULT_BYTES:
        raise ValueError(f"{path.name} is {path.stat().st_size // 2**20} MB: far too large")
    return np.load(path, allow_pickle=False)


def default_workers() -> int:
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(4, cpus))


def process_limit() -> int | None:
    """RLIMIT_NPROC for children: the tasks this user has now, plus room for a few of its own."""
    try:
        return _count_processes() + 256
    except OSError:
        return None
