"""``whitted assignment grade``: one submission against an assignment, in sandboxed child processes.

1. The student's functions are read from the submission (a folder or a
   .zip: the starter project, or just the module files) as untrusted data:
   no symbolic links, no path leaving the submission, regular files of at
   most :data:`MAX_SOURCE_BYTES`; each is spliced into a copy of the tracer
   where *every* graded function of the assignment is the student's own (a
   missing or broken one becomes a stub), so no sandbox ever holds the
   reference body of a graded function.
2. Children run the unit tests' calls and the renders (:mod:`.sandbox`),
   the visible inputs and the hidden ones in separate children (so nothing
   a child saw of hidden inputs can reach a visible message); the grader
   compares their answers with the reference's, and the images with the
   project's image-diff grader (:mod:`whitted.grading.compare`).
3. Once every child process is gone, out come Gradescope's ``results.json``
   (written atomically: a test per function, with partial credit per group
   of inputs, and a test per scene: PASS full points, WARN ``warn_credit``),
   ``report.html`` with the diff pictures, and ``report.txt`` (the staff's
   reports, with the hidden failures in full).

Without ``--hidden`` only the visible tests and references are used (what a
student runs at home); with it, the staff's hidden folder from ``make``.
"""

from __future__ import annotations

import ast
import json
import os
import pickle
import re
import shutil
import stat
import tempfile
import threading
import time
import tomllib
import warnings
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from whitted.assignments import data as testdata
from whitted.assignments.cases import adapter_for, verdict
from whitted.assignments.report import function_text, report_html, report_text, visible_max
from whitted.assignments.isolation import Isolation, default_cover, probe, protected_paths
from whitted.assignments.sandbox import Budget, Sandbox, default_workers, interpreter_added_paths
from whitted.assignments.untrusted import Untrusted, load_result_array
from whitted.assignments.spec import Assignment, FunctionSpec, SceneSpec, load_spec
from whitted.assignments.stubs import SourceError, _start_line, find_function, is_stub, splice_function, stub_function
from whitted.errors import InputError

MAX_ZIP_BYTES = 64 * 1024 * 1024
MAX_ZIP_FILES = 5000
MAX_SOURCE_BYTES = 1024 * 1024  # a module file of the submission
MAX_WALK = 20_000  # entries of a submission folder looked at
PARSE_ERRORS = (SyntaxError, ValueError, RecursionError, MemoryError, OverflowError)


class SubmissionError(InputError):
    """The submission itself cannot be graded (a bad .zip ...): the student gets a results.json saying why."""


@dataclass
class GroupOutcome:
    name: str
    points: float
    passed: bool
    message: str  # for the staff: the first problem, on visible or hidden inputs, in full
    cases: dict = field(default_factory=dict)  # part -> {"inputs": n, "ok": bool}
    seconds: float = 0.0
    visible_message: str = ""  # for the student: from visible inputs only, or a line the grader wrote

    @property
    def score(self) -> float:
        return self.points if self.passed else 0.0


@dataclass
class FunctionOutcome:
    spec: FunctionSpec
    groups: list[GroupOutcome]
    problem: str = ""  # the function could not be tested at all (file missing, syntax error)
    source: str = ""  # where the student's function was found (relative to the submission)

    @property
    def score(self) -> float:
        return round(sum(g.score for g in self.groups), 6)


@dataclass
class SceneOutcome:
    spec: SceneSpec
    verdict: str
    reason: str  # for the staff
    score: float
    table: str = ""
    report: str = ""  # relative path of the diff report
    seconds: float = 0.0
    student_reason: str = ""  # what results.json says (for hidden scenes: nothing the child wrote)


# ---------------------------------------------------------------------------
# the submission, read as untrusted data
# ---------------------------------------------------------------------------


def open_submission(path: Path, scratch: Path) -> Path:
    """The submission's folder: itself, or a .zip extracted safely into ``scratch``."""
    if path.is_dir():
        return path
    if not path.is_file():
        raise InputError("no such submission (a folder or a .zip)", str(path))
    if not zipfile.is_zipfile(path):
        raise SubmissionError("the submission must be a folder or a .zip file", path.name)
    target = scratch / "submission"
    target.mkdir(parents=True)
    try:
        with zipfile.ZipFile(path) as z:
            members = [m for m in z.infolist() if not m.is_dir()]
            if len(members) > MAX_ZIP_FILES or sum(m.file_size for m in members) > MAX_ZIP_BYTES:
                raise SubmissionError(f"the .zip is too large (at most {MAX_ZIP_FILES} files, "
                                      f"{MAX_ZIP_BYTES >> 20} MB)", path.name)
            for m in members:
                name = Path(m.filename)
                if name.is_absolute() or ".." in name.parts or not m.filename.endswith(".py"):
                    continue  # only Python files are read; nothing is written outside the folder
                if m.file_size > MAX_SOURCE_BYTES:
                    continue
                out = target / name
                out.parent.mkdir(parents=True, exist_ok=True)
                with z.open(m) as src, open(out, "wb") as dst:  # a link in the .zip becomes a plain file
                    dst.write(src.read(MAX_SOURCE_BYTES))
    except (zipfile.BadZipFile, OSError, EOFError, NotImplementedError, RuntimeError) as exc:
        raise SubmissionError(f"the .zip could not be read ({type(exc).__name__})", path.name) from None
    return target


def _python_files(root: Path) -> list[Path]:
    """Regular .py files under ``root``: symbolic links neither followed nor taken, at most MAX_WALK entries."""
    skip = {"__pycache__", ".git", ".venv", "venv", "node_modules"}
    out, seen = [], 0
    for folder, dirs, files in os.walk(root, followlinks=False):
        dirs[:] = sorted(d for d in dirs if d not in skip and not os.path.islink(os.path.join(folder, d)))
        seen += len(dirs) + len(files)
        if seen > MAX_WALK:
            break
        for name in sorted(files):
            if name.endswith(".py"):
                p = Path(folder) / name
                try:
                    if stat.S_ISREG(p.lstat().st_mode):
                        out.append(p)
                except OSError:
                    pass
    return out


def _inside(path: Path, root: Path) -> bool:
    """``path`` with every link resolved stays inside ``root`` (itself resolved)."""
    try:
        real = path.resolve(strict=True)
    except (OSError, RuntimeError):
        return False
    return root == real or root in real.parents


def find_module_file(root: Path, module: str) -> Path | None:
    """The student's file for ``whitted.x.y``: src/whitted/x/y.py, whitted/x/y.py, any .../whitted/x/y.py,
    else a file named y.py if there is exactly one.  Never a link, never a path that leaves ``root``."""
    root = root.resolve()
    rel = Path(*module.split(".")).with_suffix(".py")
    for candidate in (root / "src" / rel, root / rel):
        try:
            if stat.S_ISREG(candidate.lstat().st_mode) and _inside(candidate, root):
                return candidate
        except OSError:
            pass
    files = [p for p in _python_files(root) if _inside(p, root)]
    suffix = [p for p in files if p.parts[-len(rel.parts):] == rel.parts]
    if suffix:
        return min(suffix, key=lambda p: len(p.parts))
    same_name = [p for p in files if p.name == rel.name]
    return same_name[0] if len(same_name) == 1 else None


def read_source(path: Path) -> str:
    """A submission file's text: opened without following links or blocking (a FIFO is refused), size-capped."""
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise OSError(0, "not a regular file")
        if info.st_size > MAX_SOURCE_BYTES:
            raise OSError(0, f"larger than {MAX_SOURCE_BYTES >> 10} KB")
        data = os.read(fd, MAX_SOURCE_BYTES + 1)
    finally:
        os.close(fd)
    return data[:MAX_SOURCE_BYTES].decode(errors="replace")


def parse(text: str) -> ast.Module:
    """``ast.parse`` with every way it can fail on hostile text turned into SyntaxError."""
    try:
        return ast.parse(text)
    except SyntaxError:
        raise
    except (RecursionError, MemoryError):
        raise SyntaxError("too deeply nested or too long to parse") from None
    except (ValueError, OverflowError) as exc:
        raise SyntaxError(str(exc)[:200]) from None


def package_dir() -> Path:
    import whitted

    return Path(whitted.__file__).resolve().parent


def module_relpath(module: str) -> str:
    return str(Path(*module.split(".")).with_suffix(".py"))


def reference_text(module: str) -> str:
    return (package_dir().parent / module_relpath(module)).read_text()


# ---------------------------------------------------------------------------
# test data
# ---------------------------------------------------------------------------


def locate_data(assignment: Assignment, hidden: Path | None, scratch: Path) -> tuple[Path, tuple[str, ...], str]:
    """(data folder, parts, where it came from)."""
    if hidden is not None:
        manifest = testdata.read_manifest(hidden)
        if manifest.get("assignment") != assignment.name:
            raise InputError(f"the hidden folder is for assignment {manifest.get('assignment')!r}, "
                             f"not {assignment.name!r}", str(hidden))
        return hidden, tuple(manifest["parts"]), f"{hidden} (staff data: {', '.join(manifest['parts'])} tests)"
    beside = assignment.root / "grading" / "visible"
    if (beside / "manifest.json").is_file():
        return beside, ("visible",), f"{beside} (visible tests only)"
    stubbed = [f.id for f in assignment.functions
               if (package_dir().parent / module_relpath(f.module)).is_file()
               and is_stub(reference_text(f.module), f.function)]
    if stubbed:
        raise InputError("no test data next to the spec (grading/visible) and the installed whitted has stubs for "
                         f"{', '.join(stubbed)}: run this from the starter project, or give --hidden", str(assignment.path))
    root = scratch / "data"
    testdata.build_data(assignment, root, ("visible",), [s for s in assignment.scenes if s.visible])
    return root, ("visible",), "made now from the project's own functions (visible tests only)"


def scene_files(assignment: Assignment, scene: SceneSpec) -> list[Path]:
    """The scene file and the mesh files it names (relative to the spec folder)."""
    path = assignment.scene_path(scene)
    files = [path]
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return files
    for obj in data.get("objects", []):
        if isinstance(obj, dict) and obj.get("type") == "mesh" and isinstance(obj.get("file"), str):
            mesh = (path.parent / obj["file"]).resolve()
            if mesh.is_file() and assignment.root.resolve() in mesh.parents:
                files.append(mesh)
    return files


# ---------------------------------------------------------------------------
# grading
# ---------------------------------------------------------------------------


class Grader:
    def __init__(self, submission: Path, spec: Path, out_dir: Path, hidden: Path | None = None,
                 workers: int | None = None, sandbox: str = "auto", cover=(), keep: bool = False,
                 limits: dict | None = None, unsafe_no_sandbox: bool = False):
        self.assignment = load_spec(spec)
        self.submission_path = Path(submission)
        self.out_dir = Path(out_dir)
        self.hidden = Path(hidden) if hidden else None
        self.workers = workers or default_workers()
        self.sandbox_mode = sandbox
        self.keep = keep
        self.unsafe = unsafe_no_sandbox
        a = self.assignment.limits
        self.limits = {"function_seconds": a.function_seconds, "scene_seconds": a.scene_seconds,
                       "memory_mb": a.memory_mb, "output_kb": a.output_kb, "processes": a.processes,
                       "disk_mb": a.disk_mb, **(limits or {})}
        self.extra_cover = list(cover)
        self.notes: list[str] = []
        self.private: list[str] = []  # absolute paths no student-facing text may show

    # -- the parts ------------------------------------------------------------
    def student_sources(self, root: Path) -> dict[str, tuple[Path | None, str | None, str | None]]:
        """fid -> (file, text, problem) of each function's module in the submission."""
        found = {}
        for f in self.assignment.functions:
            path = find_module_file(root, f.module)
            if path is None:
                found[f.id] = (None, None, f"no {Path(module_relpath(f.module)).name} in the submission "
                                           f"(expected src/{module_relpath(f.module)})")
                continue
            try:
                text = read_source(path)
            except OSError as exc:
                found[f.id] = (path, None, f"cannot read {path.name}: {exc.strerror or exc}")
                continue
            try:
                tree = parse(text)
            except SyntaxError as exc:
                found[f.id] = (path, None, f"{path.name} does not parse: {exc.msg}"
                                           + (f" (line {exc.lineno})" if exc.lineno else ""))
                continue
            if find_function(tree, f.function) is None:
                found[f.id] = (path, text, f"{path.name} has no function {f.function}")
                continue
            found[f.id] = (path, text, None)
        return found

    def splice(self, functions: list[FunctionSpec], sources: dict, root: Path) -> tuple[dict, list]:
        """({pkg relpath: module text}, line map) with these functions from the student (stubs where broken)."""
        texts: dict[str, str] = {}
        for f in functions:
            rel = module_relpath(f.module)
            text = texts.get(rel) or reference_text(f.module)
            path, student, problem = sources[f.id]
            if problem is None:
                try:
                    text = splice_function(text, f.function, student)
                except SourceError as exc:
                    problem = str(exc)
                except PARSE_ERRORS:
                    problem = f"{path.name}: {f.function} is too deeply nested or too long to compile"
                if problem is not None:
                    sources[f.id] = (path, student, problem)
            if problem is not None:
                text = stub_function(text, f.function, f.lecture)
            texts[rel] = text
        line_map = []  # where each student function ended up, for the tracebacks in messages
        for f in functions:
            path, student, problem = sources[f.id]
            if problem is None:
                rel = module_relpath(f.module)
                node = find_function(parse(texts[rel]), f.function)
                theirs = find_function(parse(student), f.function)
                line_map.append({"path": rel, "start": _start_line(node), "end": node.end_lineno,
                                 "student_start": _start_line(theirs), "function": f.function,
                                 "file": shown_path(path, root)})
        return texts, line_map

    def run(self) -> dict:
        start = time.perf_counter()
        a = self.assignment
        scratch = Path(tempfile.mkdtemp(prefix="whitted-grade-")).resolve()
        os.chmod(scratch, 0o711)  # children may pass through to their own sandbox, not list or read
        private = scratch / "private"
        private.mkdir(mode=0o700)
        boxes_dir = scratch / "boxes"
        boxes_dir.mkdir(mode=0o711)
        sandboxes: list[Sandbox] = []
        try:
            data_root, parts, data_note = locate_data(a, self.hidden, private)
            self.private += [str(p) for p in (data_root, self.out_dir.resolve(), scratch, package_dir().parent)]
            self.private += interpreter_added_paths()  # e.g. an editable install's src folder, in sys.path
            if self.hidden is not None:
                self.private.append(str(self.hidden.resolve()))
            self.notes.append(f"test data: {data_note}")
            manifest = testdata.read_manifest(data_root)
            if manifest.get("spec_sha256") != a.sha256:
                self.notes.append("the test data was made from another version of the spec (make it again if points "
                                  "or groups changed)")
            changed = [f.function for f in a.functions if self.hidden is not None  # staff: their own tracer
                       and (digest := testdata.reference_digest(f)) is not None
                       and manifest.get("references", {}).get(f.id) not in (None, digest)]
            if changed:
                self.notes.append(f"the project's own {', '.join(changed)} changed since the test data was made: "
                                  "make it again, or the expected answers may be stale")
            scenes = [s for s in a.scenes if s.visible or "hidden" in parts]
            skipped = [s for s in a.scenes if s not in scenes]
            if skipped:
                self.notes.append(f"{len(skipped)} hidden scene(s) not graded here: they are in the staff's hidden tests")
            self.out_dir.mkdir(parents=True, exist_ok=True)
            staff = [data_root, self.out_dir, private, *self.extra_cover] + ([self.hidden] if self.hidden else [])
            cover = default_cover(staff)
            isolation = probe(cover, self.sandbox_mode, tuple(protected_paths(staff)))
            self._check_isolation(isolation)
            root = open_submission(self.submission_path, private).resolve()
            self.private.append(str(root))
            sources = self.student_sources(root)
            texts, line_map = self.splice(list(a.functions), sources, root)

            def box(label: str) -> Sandbox:
                b = Sandbox(boxes_dir, label, texts, package_dir(), isolation, cover, exclude=excluded(a))
                b.line_map = line_map
                sandboxes.append(b)
                return b

            jobs = []  # (kind, key, [(part, sandbox, items)])
            for f in a.functions:
                if sources[f.id][2] is not None:
                    continue
                runs = [(part, box(f"{testdata.slug(f.function)}-{part}"), self._function_items(f, data_root, part))
                        for part in parts]
                jobs.append(("function", f.id, runs))
            for part in ("visible", "hidden"):
                chosen = [s for s in scenes if s.visible == (part == "visible")]
                if chosen:
                    jobs.append(("scenes", part, [(part, box(f"scenes-{part}"), self._scene_items(chosen))]))
            for b in sandboxes:  # no sandbox sees another
                b.cover = sorted(set(b.cover) | {str(o.root) for o in sandboxes if o is not b})
            cancel = threading.Event()

            def run_job(kind, key, runs):
                budget = Budget(self.limits["function_seconds"]) if kind == "function" else None
                out = {}
                for part, b, items in runs:
                    seconds = None if kind == "function" else [self.limits["scene_seconds"]] * len(items)
                    out[part] = (items, b.run(items, self.limits, seconds, budget=budget, files=result_files,
                                              cancel=cancel))
                return out

            with ThreadPoolExecutor(self.workers) as pool:
                futures = [pool.submit(run_job, *job) for job in jobs]
                try:
                    import whitted.grading.compare  # noqa: F401 -- slow imports, while the children work
                    import whitted.grading.report  # noqa: F401
                    finished = [fut.result() for fut in futures]
                except BaseException:
                    cancel.set()
                    raise
            if not all(b.kill_all() for b in sandboxes):
                raise RuntimeError("a child process of the student's code could not be killed")
            by_function = {key: r for (kind, key, _), r in zip(jobs, finished) if kind == "function"}
            scene_results = {}
            for (kind, key, _), r in zip(jobs, finished):
                if kind == "scenes":
                    items, results = r[key]
                    scene_results.update({item["name"]: res for item, res in zip(items, results)})
            functions = [self._function_outcome(f, sources, root, data_root, parts, by_function.get(f.id))
                         for f in a.functions]
            scene_outcomes = self._scene_outcomes(scenes, scene_results, data_root)
            for b in sandboxes:
                b.kill_all()
            seconds = time.perf_counter() - start
            return self._write(functions, scene_outcomes, isolation, seconds, parts)
        finally:
            if not self.keep:
                for b in sandboxes:
                    b.cleanup()
                shutil.rmtree(scratch, ignore_errors=True)
            else:
                for b in sandboxes:
                    b.kill_all()
                self.notes.append(f"kept: {scratch}")

    def _check_isolation(self, isolation: Isolation) -> None:
        """Official grading refuses to run student code where it could reach the staff's files."""
        if not isolation.python_ok:
            raise InputError(f"student code cannot run in the sandbox here: {isolation.problems[-1]}; install Python "
                             "and numpy where other users may read them, or grade where namespaces work")
        if self.hidden is None or isolation.safe or self.unsafe:
            if self.hidden is not None and not isolation.safe:
                self.notes.append("UNSAFE: graded with --unsafe-no-sandbox; student code could read the hidden tests")
            return
        if isolation.readable:
            raise InputError("official grading (--hidden) refused: the child's unprivileged user could read "
                             f"{', '.join(isolation.readable[:4])} (no mount namespace here to hide it); make them "
                             "unreadable to other users (chmod -R o-rwx), or pass --unsafe-no-sandbox")
        raise InputError("official grading (--hidden) refused: this machine gives neither namespaces nor a way to "
                         f"run student code as another user ({isolation.reason or 'no unshare'}; the grader is not "
                         "root); run it as root or where `unshare` works, or pass --unsafe-no-sandbox")

    def _function_items(self, f: FunctionSpec, data_root: Path, part: str) -> list[dict]:
        items = []
        for group in f.groups:
            stem = testdata.group_stem(data_root, f, group, part)
            if not testdata.file_of(stem, ".json").is_file():
                raise InputError(f"no test data for {f.id} group {group!r} ({part}); make the data again", str(data_root))
            calls = testdata.load_calls(stem)
            items.append({"id": f"{testdata.slug(group)}", "kind": "unit", "adapter": f.id,
                          "calls": pickle.dumps(calls), "count": len(calls), "group": group})
        return items

    def _scene_items(self, scenes: list[SceneSpec]) -> list[dict]:
        from whitted.scene.load import load_scene

        items = []
        for s in scenes:  # parsed here: the child gets the scene, not the files
            scene = load_scene(self.assignment.scene_path(s))
            items.append({"id": f"scene-{s.name}", "kind": "scene", "name": s.name, "scene": pickle.dumps(scene),
                          "overrides": dict(s.overrides)})
        return items

    # -- evaluation -------------------------------------------------------------
    def _function_outcome(self, f: FunctionSpec, sources, root, data_root, parts, runs) -> FunctionOutcome:
        path, _, problem = sources[f.id]
        shown = shown_path(path, root) if path is not None else ""
        if problem is not None:
            return FunctionOutcome(f, [GroupOutcome(g, p, False, problem, visible_message=problem)
                                       for g, p in f.groups.items()], problem, shown)
        adapter = adapter_for(f.id)
        outcome = FunctionOutcome(f, [], source=shown)
        for index, (group, points) in enumerate(f.groups.items()):
            per_part = {}
            for part in parts:
                stem = testdata.group_stem(data_root, f, group, part)
                calls = testdata.load_calls(stem)
                expected = testdata.load_expected(testdata.file_of(stem, ".expected.npz"), len(calls))
                per_part[part] = self._part(adapter, calls, expected, runs[part][1][index])
            outcome.groups.append(self._group(group, points, per_part))
        return outcome

    def _part(self, adapter, calls, expected, result) -> dict:
        """One part's verdict on a group: {"inputs", "ok", "message", "seconds"}."""
        rows = sum(len(next(iter(c["arrays"].values()))) if c["arrays"] else 1 for c in calls)
        out = {"inputs": rows, "ok": False, "message": "", "seconds": result.seconds, "process": True}
        if result.status is None or "calls" not in result.status:
            out["message"] = (result.problem if result.status is None else
                              result.status.get("error", "the test did not run")) or "no result"
            return out
        status = result.status
        first = None
        for k, (call, exp) in enumerate(zip(calls, expected)):
            r = status["calls"][k] if k < len(status["calls"]) else {"ok": False, "error": "no result"}
            if r.get("ok"):
                try:
                    got = {}
                    for name in r["outputs"]:
                        data = result.files.get(f"{k}.{name}.npy")
                        if isinstance(data, Exception) or data is None:
                            raise Untrusted(str(data) if data is not None else f"no file for {name}")
                        got[name] = load_result_array(data)
                    message = verdict(adapter, call, exp, got)
                except Exception as exc:  # noqa: BLE001 -- a result file we cannot use is a failed case
                    message = f"its answer could not be read ({type(exc).__name__}: {exc})"
            else:
                message = str(r.get("error", "failed"))[:2000]
            if message is not None and first is None:
                first = message
        out["ok"] = first is None
        out["message"] = first or ""
        out["process"] = False
        if status.get("too_much_output"):
            out["ok"] = False
            begin = status.get("printed_start", "")[:300]
            out["message"] = (f"printed {status.get('printed', 0) / 1024:.0f} KB, more than the "
                              f"{self.limits['output_kb']:g} KB allowed per test; it starts: {begin!r}"
                              + (f"; also: {first}" if first else ""))
        return out

    def _group(self, group, points, per_part: dict) -> GroupOutcome:
        cases = {p: {"inputs": r["inputs"], "ok": r["ok"]} for p, r in per_part.items()}
        passed = all(r["ok"] for r in per_part.values())
        several = len(per_part) > 1
        staff = next(((f"({p} inputs) " if several and not r["process"] else "") + r["message"]
                      for p, r in per_part.items() if not r["ok"]), "")
        visible = per_part.get("visible", {"ok": True})
        student = visible["message"] if not visible["ok"] else ""
        hidden = per_part.get("hidden")
        if hidden is not None and not hidden["ok"]:
            student += ("\n" if student else "") + ("failed on hidden inputs (the details are for the staff only)"
                                                    if visible["ok"] else "and on hidden inputs")
        seconds = sum(r["seconds"] for r in per_part.values())
        return GroupOutcome(group, points, passed, staff, cases, seconds, student)

    def _scene_outcomes(self, scenes, results: dict, data_root) -> list[SceneOutcome]:
        from whitted.grading.compare import Result, compare_files
        from whitted.grading.diagnosis import hard_fail
        from whitted.grading.gradescope import Points
        from whitted.grading.report import format_table, write_report

        points = Points(default=0.0, warn_credit=self.assignment.warn_credit,
                        scenes={s.name: s.points for s in scenes})
        outcomes = []
        for s in scenes:
            result = results[s.name]
            ref = data_root / "references" / f"{s.name}.npy"
            if not ref.is_file():
                raise InputError(f"no reference image for scene {s.name!r} in the test data", str(data_root))
            thresholds = self.assignment.thresholds_of(s)
            folder = self.out_dir / "scenes" / s.name
            folder.mkdir(parents=True, exist_ok=True)
            problem = result.problem
            # a hidden scene shows nothing the child wrote: of a process failure, the grader's own first words
            student_problem = problem if s.visible or problem is None else problem.split(":")[0]
            image_path = None
            if problem is None and result.status is not None:
                if result.status.get("ok"):
                    try:
                        data = result.files.get("image.npy")
                        if isinstance(data, Exception) or data is None:
                            raise Untrusted(str(data) if data is not None else "no image.npy")
                        image = load_result_array(data)
                        want = np.load(ref, mmap_mode="r").shape
                        if image.dtype.kind not in "fiu" or image.shape != want:
                            raise ValueError(f"the render is an array of {image.dtype} with shape {image.shape}, "
                                             f"expected {want}")
                        image_path = folder / "render.npy"
                        np.save(image_path, image.astype(np.float32))
                    except Exception as exc:  # noqa: BLE001
                        problem = f"the render could not be read ({str(exc)[:300]})"
                        student_problem = problem if s.visible else "the render could not be read"
                else:
                    error = str(result.status.get("error", "?"))[:2000]
                    problem = "the render failed: " + error
                    student_problem = problem if s.visible else "the render failed: " + exception_name(error)
                if result.status.get("too_much_output"):
                    problem = student_problem = (
                        f"printed {result.status.get('printed', 0) / 1024:.0f} KB while rendering, more than the "
                        f"{self.limits['output_kb']:g} KB allowed")
                    image_path = None
            diff = None
            if image_path is not None:
                try:
                    with warnings.catch_warnings():  # e.g. numpy's RankWarning from the gamma fit of a wild image
                        warnings.simplefilter("ignore")
                        diff = compare_files(image_path, ref, thresholds)
                except Exception as exc:  # noqa: BLE001 -- a bug in the grader must not stop the grading
                    problem = student_problem = f"the image grader failed on this render ({type(exc).__name__})"
            if diff is None:
                diff = Result("(no image)", str(ref), thresholds, hard_fail(problem or "no image"))
            write_report(diff, folder, title=f"{self.assignment.title}: {s.name}")
            if image_path is None:  # show the reference on its own
                from whitted.grading.metrics import encode
                from whitted.grading.report import write_png

                write_png(folder / "reference.png", encode(np.load(ref)))
            # the table without its last line (file paths of the staff's folders), and none for a missing image
            table = "\n".join(line for line in format_table(diff).splitlines()[1:] if not line.startswith("  (test "))
            reason = diff.reason if image_path is not None else (problem or diff.reason)
            outcomes.append(SceneOutcome(s, diff.verdict, reason, points.score(s.name, diff.verdict),
                                         table.strip("\n") if image_path is not None else "",
                                         f"scenes/{s.name}/report.html", result.seconds,
                                         diff.reason if image_path is not None else (student_problem or diff.reason)))
        return outcomes

    # -- output -------------------------------------------------------------------
    def scrub(self, text: str) -> str:
        """Student-facing text without any absolute path of the grader's (staff, output, scratch, package)."""
        for path in sorted(set(self.private), key=len, reverse=True):
            text = text.replace(path, "<grader>")
        return re.sub(r"/tmp/whitted-[\w.-]+", "<grader>", text)

    def _write(self, functions, scenes, isolation: Isolation, seconds, parts) -> dict:
        from whitted.grading.gradescope import Points, results_json, schema_problems

        a = self.assignment
        points = Points(default=0.0, warn_credit=a.warn_credit, scenes={s.spec.name: s.spec.points for s in scenes})
        scene_rows = [{"scene": s.spec.name, "verdict": s.verdict, "reason": s.student_reason,
                       "table": s.table} for s in scenes]
        results = results_json(scene_rows, points, seconds)
        for test, s in zip(results["tests"], scenes):
            test["name"] = f"scene {s.spec.name}"
            if not s.spec.visible:
                test["visibility"] = "after_published"
        function_tests = []
        for f in functions:
            test = {"name": f"{f.spec.function} ({f.spec.module})", "score": f.score, "max_score": f.spec.points,
                    "output": function_text(f, student=True), "visibility": "visible",
                    "status": "passed" if f.score >= f.spec.points else "failed"}
            function_tests.append(test)
        results["tests"] = function_tests + results["tests"]
        for number, test in enumerate(results["tests"], start=1):
            test["number"] = str(number)
            test["output"] = self.scrub(test["output"])
        results["score"] = round(sum(t["score"] for t in results["tests"]), 6)
        total = a.max_score if "hidden" in parts else visible_max(a)
        results["output"] = self.scrub(
            f"{a.title}: {results['score']:g} of {total:g} points "
            f"({'visible and hidden' if 'hidden' in parts else 'visible'} tests).\n"
            + "\n".join(f"sandbox: {line}" for line in isolation.lines(self.limits)))
        problems = schema_problems(results)
        if problems:  # a bug here, not the student's
            raise RuntimeError(f"results.json would break Gradescope's format: {problems}")
        write_atomic(self.out_dir / "results.json", json.dumps(results, indent=2, allow_nan=False) + "\n")
        text = report_text(a, functions, scenes, isolation, self.limits, seconds, results["score"], parts, self.notes)
        write_atomic(self.out_dir / "report.txt", text)
        write_atomic(self.out_dir / "report.html", report_html(a, functions, scenes, isolation, self.limits, seconds,
                                                               results["score"], parts, self.notes))
        return {"score": results["score"], "max_score": total,
                "seconds": round(seconds, 2), "results": results, "text": text, "isolation": isolation.to_dict(),
                "functions": {f.spec.id: {"score": f.score, "groups": {g.name: g.passed for g in f.groups},
                                          "messages": {g.name: g.message for g in f.groups}} for f in functions},
                "scenes": {s.spec.name: {"score": s.score, "verdict": s.verdict, "reason": s.reason} for s in scenes}}


def result_files(item_id: str, status: dict) -> list[str]:
    """The result files the grader reads for an item (named by its validated status)."""
    if "calls" in status:
        return [f"{k}.{name}.npy" for k, c in enumerate(status["calls"]) if c["ok"] for name in c["outputs"]]
    return ["image.npy"] if status.get("ok") else []


def exception_name(error: str) -> str:
    """What a hidden test may show of a child's error text: its exception's name, nothing the child chose."""
    if error.startswith("not written yet"):
        return "not written yet (it raises NotImplementedError)"
    if error.startswith("ran out of memory"):
        return "ran out of memory"
    name = error.split(":", 1)[0].strip()
    return name if name.isidentifier() and len(name) <= 60 else "an exception"


def shown_path(path: Path | None, root: Path) -> str:
    """A submission file as the student knows it: relative to the submission (never an absolute path)."""
    if path is None:
        return ""
    try:
        return str(path.relative_to(root))
    except ValueError:
        return path.name


def excluded(a: Assignment) -> list[str]:
    """Package-relative paths the sandboxes leave out, as the starter does (``reference``, ...)."""
    return [str(Path(*m.split(".")[1:])) for m in a.exclude]


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader sees the old file or the new one, never half of one."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def failed_results(reason: str, max_score: float | None = None) -> dict:
    """A results.json for a submission that could not be graded at all: zero, and the reason."""
    results = {"score": 0.0, "output": f"This submission could not be graded: {reason}", "visibility": "visible",
               "stdout_visibility": "hidden", "tests": []}
    if max_score is not None:
        results["tests"] = [{"name": "grading", "score": 0.0, "max_score": max_score, "status": "failed",
                             "output": reason, "visibility": "visible", "number": "1"}]
    return results


def grade_submission(submission, spec, out_dir, **options) -> dict:
    grader = Grader(Path(submission), Path(spec), Path(out_dir), **options)
    try:
        return grader.run()
    except SubmissionError as exc:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        write_atomic(Path(out_dir) / "results.json",
                     json.dumps(failed_results(exc.message, grader.assignment.max_score), indent=2) + "\n")
        raise
    except InputError:
        raise
    except Exception as exc:  # a bug of the grader: the student still gets a results.json, the staff the traceback
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        write_atomic(Path(out_dir) / "results.json", json.dumps(failed_results(
            f"the autograder failed ({type(exc).__name__}); this is not a problem of your code and the staff "
            "will look at it", grader.assignment.max_score), indent=2) + "\n")
        raise
