"""What the sandbox can enforce on this machine: one probe child started as a test would be, and its report.

:func:`probe` tries namespaces (``unshare``) and the privilege drop, checks the
network, the covered paths and the files the child's user can still read;
:class:`Isolation` says it in the report's words; :func:`gradescope_lines`
says what Gradescope's container is expected to give.
"""

from __future__ import annotations

import json
import pickle
import shutil
import socket
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from whitted.assignments.processes import CGroup, UidPool, is_root
from whitted.assignments.sandbox import (FILE_MB, child_command, child_environment, install_runner,
                                         interpreter_added_paths, make_layout, python_paths)


@dataclass
class Isolation:
    """What the sandbox can enforce on this machine (the report's "sandbox" lines)."""

    mode: str  # "namespaces" (network, mounts, pids) or "plain" (none)
    uid_drop: bool = False  # the grader is root: children run as their own unprivileged uid
    user_namespace: bool = False  # namespaces made by an unprivileged grader (children: its user, no capabilities)
    network_cut: bool = False
    hidden: list = field(default_factory=list)  # paths covered by empty mounts
    not_hidden: list = field(default_factory=list)
    read_only: bool = False
    locked: bool = False
    cgroup: str = ""  # what the cgroup v2 gives, in words ("" = none)
    readable: list = field(default_factory=list)  # protected paths the child could still read
    python_ok: bool = True  # the child's user can read the interpreter and numpy
    problems: list = field(default_factory=list)
    reason: str = ""  # why namespaces are not used

    @property
    def safe(self) -> bool:
        """Student code is kept from the grader's files: namespaces, or another uid with nothing readable."""
        if self.mode == "namespaces":
            return self.network_cut and not self.readable
        return self.uid_drop and not self.readable

    def lines(self, limits: dict) -> list[str]:
        out = [f"time limit: {limits['function_seconds']:g} s per function (all its test groups together), "
               f"{limits['scene_seconds']:g} s per scene (wall clock; every process of the test is killed)",
               f"memory limit: {limits['memory_mb']} MB for all the test's processes together (the watcher sums "
               "them; RLIMIT_AS per process" + (", cgroup memory.max" if "memory.max" in self.cgroup else "") + ")",
               f"processes: at most {limits.get('processes', 16)} at once"
               + (" (RLIMIT_NPROC of the test's own uid)" if self.uid_drop else
                  " (pids namespace; RLIMIT_NPROC counts the grader's user)" if self.mode == "namespaces" else
                  " (RLIMIT_NPROC: NOT enforceable, the child runs as the grader's user)"),
               f"output: {limits['output_kb']:g} KB printed per test; files: {limits.get('disk_mb', 200):g} MB in "
               f"all, {FILE_MB} MB each (RLIMIT_FSIZE); no core dumps"]
        if self.uid_drop:
            out.append("user: each test runs as its own unprivileged uid (no groups, no_new_privs); every process "
                       "of that uid is killed before results are written")
        elif self.user_namespace:
            out.append("user: the grader's own (not root): a user namespace, every capability dropped")
        else:
            out.append("user: the grader's own: student code could do anything the grader's user can")
        if self.mode == "namespaces":
            out.append("network: cut (a new network namespace: only the loopback interface, down; "
                       "a connection to a port on the grader's loopback was refused)" if self.network_cut
                       else "network: a network namespace was made but the check did not pass")
            out.append("files: the child sees only its sandbox's out/ and tmp/ writable; the rest read-only"
                       if self.read_only else "files: some mounts could not be made read-only")
            if self.hidden:
                out.append(f"hidden from the child: {len(self.hidden)} paths covered by empty mounts, from among the "
                           "installed whitted, the project, the staff, output and scratch folders, the other "
                           "sandboxes and the home folder (a folder the child cannot enter needs no cover)")
            if self.not_hidden:
                out.append(f"could not be covered: {len(self.not_hidden)} paths")
            if self.user_namespace:
                out.append("mounts locked by a nested user namespace" if self.locked
                           else "mounts NOT locked: a determined child could unmount the covers")
        else:
            out.append(f"network: NOT cut ({self.reason or 'namespaces are not available'}); the child could reach "
                       "the network")
            out.append("files: permissions only (" + ("the staff's and grader's files must not be readable by "
                                                      "other users" if self.uid_drop else
                                                      "the child could read and write what the grader's user may")
                       + ")")
        out.append(f"cgroup v2: {self.cgroup}" if self.cgroup else "cgroup v2: none writable here (the watcher and "
                   "RLIMITs limit the tree)")
        if self.readable:
            out.append(f"NOT protected: {len(self.readable)} protected paths are readable by the child's user")
        out += [f"note: {p}" for p in self.problems]
        return out

    def to_dict(self) -> dict:
        return dict(self.__dict__, safe=self.safe)


def gradescope_lines() -> list[str]:
    """What Gradescope's autograder container is expected to give (it cannot be probed from here)."""
    return [
        "user: the autograder runs as root in a Docker container, so each test runs as its own unprivileged uid "
        "(RLIMIT_NPROC per uid, every process of the uid killed before results are written)",
        "namespaces: usually refused (Docker's default seccomp profile and missing CAP_SYS_ADMIN block unshare "
        "and mount): expect mode plain + uid; `whitted assignment sandbox` in setup.sh prints what the image gives",
        "network: not cut by the sandbox without namespaces (turn the network off in the assignment's "
        "autograder settings if Gradescope offers it)",
        "files: setup.sh and run_autograder make the staff's files and the installed whitted unreadable to other "
        "users (chmod go-rwx), so official grading is allowed; the grader checks it before every grading",
        "cgroup v2: usually not writable inside the container: the watcher sums the uid's memory and files",
    ]


_PROBED: dict = {}


def installed_package() -> Path:
    import whitted

    return Path(whitted.__file__).resolve().parent


def reference_copies() -> list[Path]:
    """Every copy of whitted the child could find: the installed package (this process's) and any other on the
    child interpreter's path (an editable install of another checkout, say): each holds the reference bodies."""
    copies = [installed_package()]
    for entry in interpreter_added_paths():
        package = (Path(entry) / "whitted").resolve()
        if (package / "__init__.py").is_file() and package not in copies:
            copies.append(package)
    return copies


def project_of(package: Path) -> list[Path]:
    """The project folder of a package in a ``src`` layout (its tests and notes), if there is one."""
    project = package.parent.parent
    return [project] if package.parent.name == "src" and (project / "pyproject.toml").is_file() else []


def default_cover(extra=()) -> list[str]:
    """Paths the child must not see: the grader's package and project, the home folder's contents, ``extra``.

    The interpreter, its site-packages folders (numpy and what else the child imports), and the
    temporary folder stay visible; a folder that holds one of them (a virtual environment inside the
    project, Python or a user site under the home folder) is not covered whole but replaced by its
    other contents, level by level down to what must stay."""
    import site

    import numpy as np

    sites = [*getattr(site, "getsitepackages", list)(), site.getusersitepackages()]
    keep = {Path(p).resolve() for p in (sys.prefix, sys.base_prefix, sys.executable, Path(np.__file__).parent,
                                        tempfile.gettempdir(), *sites)}
    paths = []
    for package in reference_copies():
        paths += [package, *project_of(package)]
    home = Path.home()
    if home.is_dir() and home != Path("/"):
        paths.append(home)
    paths += [Path(p) for p in extra]

    def coverable(p: Path) -> list[Path]:  # p itself, or (where it holds what must stay) its other contents
        if p in keep:
            return []
        if not any(p in k.parents for k in keep):
            return [p]
        try:
            children = sorted(c for c in p.iterdir() if not c.is_symlink())
        except OSError:
            return []
        return [q for c in children for q in coverable(c.resolve())]

    chosen = sorted({q for p in paths if p.exists() for q in coverable(p.resolve())}, key=lambda p: len(p.parts))
    out: list[Path] = []
    for p in chosen:  # a path inside one already covered is hidden with it
        if not any(q in p.parents for q in out):
            out.append(p)
    return sorted(str(p) for p in out)


def protected_paths(extra=()) -> list[str]:
    """What the child must not read: the installed package (the reference), the project, ``extra`` (staff, output)."""
    paths = []
    for package in reference_copies():
        paths += [package / "geometry", package, *(project / "src" for project in project_of(package))]
    return [str(p) for p in [*paths, *map(Path, extra)] if Path(p).exists()]


def probe(cover: list[str], mode: str = "auto", protected=()) -> Isolation:
    """Try the namespaces and the privilege drop once (about 0.2 s); the answer is kept for the process."""
    key = (mode, tuple(cover), tuple(protected))
    if key in _PROBED:
        return _PROBED[key]
    if mode == "plain":
        result = _probe_child(cover, protected, namespaces=False)
        result.reason = "plain mode was asked for (--sandbox plain)"
    elif not sys.platform.startswith("linux") or shutil.which("unshare") is None:
        result = _probe_child(cover, protected, namespaces=False)
        result.reason = "no `unshare` command on this machine"
    else:
        result = _probe_child(cover, protected, namespaces=True)
        if result.mode != "namespaces":
            fallback = _probe_child(cover, protected, namespaces=False)
            fallback.reason = result.reason
            result = fallback
    if mode == "namespaces" and result.mode != "namespaces":
        from whitted.errors import InputError

        raise InputError(f"--sandbox namespaces: not available here ({result.reason})")
    _PROBED[key] = result
    return result


def _probe_child(cover: list[str], protected, namespaces: bool) -> Isolation:
    """Start one child as a test would run and read its report (what it could see and do)."""
    uids = UidPool.take() if is_root() else None
    base = Path(tempfile.mkdtemp(prefix="whitted-probe-"))
    listener = socket.socket()
    try:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        outside = base / "outside"
        outside.mkdir()
        root = base / "box"
        make_layout(root, uids)
        install_runner(root)
        box = {"root": str(root), "cover": list(cover), "namespaces": namespaces, "uid": uids, "keep": python_paths(),
               "user_namespace": namespaces and not is_root(), "probe_port": listener.getsockname()[1],
               "outside": str(outside), "protected": list(protected), "check": list(cover)}
        job = {"probe": True, "sandbox": box}
        try:
            done = subprocess.run(child_command(namespaces, root), input=pickle.dumps(job), cwd=root / "tmp",
                                  env=child_environment(root), capture_output=True, timeout=30)
        except subprocess.TimeoutExpired:
            return Isolation("plain", reason="the sandbox check did not finish in 30 s")
        try:
            report = json.loads(done.stdout.decode(errors="replace") or "null")
        except (ValueError, RecursionError):
            report = None
        if done.returncode != 0 or not isinstance(report, dict):
            why = done.stderr.decode(errors="replace").strip().splitlines()
            why = why[-1] if why else f"exit status {done.returncode}"
            return Isolation("plain", reason=f"{'unshare' if namespaces else 'the child'} failed: {why}")
        net = report.get("network") or {}
        uid_drop = uids is not None and report.get("uid") == uids == report.get("uid_now")
        iso = Isolation("namespaces" if namespaces else "plain", uid_drop=uid_drop,
                        user_namespace=namespaces and not is_root(), network_cut=bool(net.get("cut")),
                        hidden=report.get("hidden", []), not_hidden=report.get("not_hidden", []),
                        read_only=bool(report.get("read_only")), locked=bool(report.get("locked")),
                        cgroup=CGroup.describe(), readable=list(report.get("readable", [])),
                        problems=list(report.get("problems", [])))
        iso.python_ok = bool(report.get("python_ok", True))
        if not iso.python_ok:
            iso.problems.append(f"the child's user cannot read the Python installation ({report.get('python_problem')})")
        leaked = [p for p, listing in (report.get("cover_check") or {}).items() if listing not in ([], "")]
        if namespaces and leaked:
            iso.problems.append(f"{len(leaked)} covered paths still show files")
            iso.readable += leaked
        if report.get("outside_writable"):
            iso.read_only = False
            iso.problems.append("a folder outside the sandbox was writable by the child")
        if namespaces and not iso.network_cut:
            iso.problems.append(f"network check: {net}")
        if is_root() and not uid_drop:
            iso.problems.append("the privilege drop did not take")
        return iso
    finally:
        listener.close()
        shutil.rmtree(base, ignore_errors=True)
        if uids is not None:
            UidPool.give_back(uids)
