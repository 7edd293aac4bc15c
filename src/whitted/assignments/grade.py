"""``whitted assignment grade``: one submission against an assignment, in sandboxed child processes.

1. The student's functions are taken from the submission (a folder or a
   .zip: the starter project, or just the module files) and spliced into a
   copy of the tracer -- one function at a time for its unit tests, all of
   them for the scene renders (a missing or broken function becomes a stub).
2. Children run the unit tests' calls and the renders (:mod:`.sandbox`);
   the grader compares their answers with the reference's, and the images
   with the project's image-diff grader (:mod:`whitted.grading.compare`).
3. Out come Gradescope's ``results.json`` (a test per function, with partial
   credit per group of inputs, and a test per scene: PASS full points, WARN
   ``warn_credit``), ``report.html`` with the diff pictures, ``report.txt``.

Without ``--hidden`` only the visible tests and references are used (what a
student runs at home); with it, the staff's hidden folder from ``make``.
"""

from __future__ import annotations

import ast
import html
import json
import shutil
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
from whitted.assignments.sandbox import (Isolation, Sandbox, default_cover, default_workers, load_result_array, probe,
                                         process_limit)
from whitted.assignments.spec import Assignment, FunctionSpec, SceneSpec, load_spec
from whitted.assignments.stubs import SourceError, _start_line, find_function, is_stub, splice_function, stub_function
from whitted.errors import InputError

MAX_ZIP_BYTES = 64 * 1024 * 1024
MAX_ZIP_FILES = 5000


@dataclass
class GroupOutcome:
    name: str
    points: float
    passed: bool
    message: str
    cases: dict = field(default_factory=dict)  # part -> (passed, total)
    seconds: float = 0.0

    @property
    def score(self) -> float:
        return self.points if self.passed else 0.0


@dataclass
class FunctionOutcome:
    spec: FunctionSpec
    groups: list[GroupOutcome]
    problem: str = ""  # the function could not be tested at all (file missing, syntax error)
    source: str = ""  # where the student's function was found

    @property
    def score(self) -> float:
        return round(sum(g.score for g in self.groups), 6)


@dataclass
class SceneOutcome:
    spec: SceneSpec
    verdict: str
    reason: str
    score: float
    table: str = ""
    report: str = ""  # relative path of the diff report
    seconds: float = 0.0


# ---------------------------------------------------------------------------
# the submission
# ---------------------------------------------------------------------------


def open_submission(path: Path, scratch: Path) -> Path:
    """The submission's folder: itself, or a .zip extracted safely into ``scratch``."""
    if path.is_dir():
        return path
    if not path.is_file():
        raise InputError("no such submission (a folder or a .zip)", str(path))
    if not zipfile.is_zipfile(path):
        raise InputError("the submission must be a folder or a .zip file", str(path))
    target = scratch / "submission"
    target.mkdir(parents=True)
    with zipfile.ZipFile(path) as z:
        members = [m for m in z.infolist() if not m.is_dir()]
        if len(members) > MAX_ZIP_FILES or sum(m.file_size for m in members) > MAX_ZIP_BYTES:
            raise InputError(f"the .zip is too large (at most {MAX_ZIP_FILES} files, {MAX_ZIP_BYTES >> 20} MB)", str(path))
        for m in members:
            name = Path(m.filename)
            if name.is_absolute() or ".." in name.parts or not m.filename.endswith(".py"):
                continue  # only Python files are read; nothing is written outside the folder
            out = target / name
            out.parent.mkdir(parents=True, exist_ok=True)
            with z.open(m) as src, open(out, "wb") as dst:
                dst.write(src.read(MAX_ZIP_BYTES))
    return target


def find_module_file(root: Path, module: str) -> Path | None:
    """The student's file for ``whitted.x.y``: src/whitted/x/y.py, whitted/x/y.py, any .../whitted/x/y.py,
    else a file named y.py if there is exactly one."""
    rel = Path(*module.split(".")).with_suffix(".py")
    for candidate in (root / "src" / rel, root / rel):
        if candidate.is_file() and not candidate.is_symlink():  # a link could point at the grader's files
            return candidate
    skip = {"__pycache__", ".git", ".venv", "venv", "node_modules"}
    files = [p for p in root.rglob("*.py") if not (skip & set(p.relative_to(root).parts)) and not p.is_symlink()]
    suffix = [p for p in files if p.parts[-len(rel.parts):] == rel.parts]
    if suffix:
        return min(suffix, key=lambda p: len(p.parts))
    same_name = [p for p in files if p.name == rel.name]
    return same_name[0] if len(same_name) == 1 else None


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
                 limits: dict | None = None):
        self.assignment = load_spec(spec)
        self.submission_path = Path(submission)
        self.out_dir = Path(out_dir)
        self.hidden = Path(hidden) if hidden else None
        self.workers = workers or default_workers()
        self.sandbox_mode = sandbox
        self.keep = keep
        a = self.assignment.limits
        self.limits = {"function_seconds": a.function_seconds, "scene_seconds": a.scene_seconds,
                       "memory_mb": a.memory_mb, "output_kb": a.output_kb, **(limits or {})}
        self.extra_cover = list(cover)
        self.notes: list[str] = []

    # -- the parts ------------------------------------------------------------
    def student_sources(self, root: Path) -> dict[str, tuple[Path | None, str | None, str]]:
        """fid -> (file, text, problem) of each function's module in the submission."""
        found = {}
        for f in self.assignment.functions:
            path = find_module_file(root, f.module)
            if path is None:
                found[f.id] = (None, None, f"no {Path(module_relpath(f.module)).name} in the submission "
                                           f"(expected src/{module_relpath(f.module)})")
                continue
            try:
                text = path.read_text(errors="replace")[:2_000_000]
            except OSError as exc:
                found[f.id] = (path, None, f"cannot read {path.name}: {exc.strerror}")
                continue
            try:
                tree = ast.parse(text)
            except SyntaxError as exc:
                found[f.id] = (path, text, f"{path.name} does not parse: {exc.msg} (line {exc.lineno})")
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
                    sources[f.id] = (path, student, problem)
            if problem is not None:
                text = stub_function(text, f.function, f.lecture)
            texts[rel] = text
        line_map = []  # where each student function ended up, for the tracebacks in messages
        for f in functions:
            path, student, problem = sources[f.id]
            if problem is None:
                rel = module_relpath(f.module)
                node = find_function(ast.parse(texts[rel]), f.function)
                theirs = find_function(ast.parse(student), f.function)
                shown = str(path.relative_to(root)) if root in path.parents else path.name
                line_map.append({"path": rel, "start": _start_line(node), "end": node.end_lineno,
                                 "student_start": _start_line(theirs), "function": f.function, "file": shown})
        return texts, line_map

    def run(self) -> dict:
        start = time.perf_counter()
        a = self.assignment
        scratch = Path(tempfile.mkdtemp(prefix="whitted-grade-"))
        sandboxes: list[Sandbox] = []
        try:
            data_root, parts, data_note = locate_data(a, self.hidden, scratch)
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
            root = open_submission(self.submission_path, scratch).resolve()
            sources = self.student_sources(root)
            self.out_dir.mkdir(parents=True, exist_ok=True)
            cover = default_cover([data_root, self.out_dir, scratch, *self.extra_cover])
            isolation = probe(cover, self.sandbox_mode)
            self.limits["processes"] = process_limit() if isolation.mode != "plain" else None
            jobs = []
            for f in a.functions:
                if sources[f.id][2] is not None:
                    continue
                jobs.append(("function", f, self._function_job(f, sources, root, data_root, parts, isolation, cover)))
            if scenes:
                jobs.append(("scenes", None, self._scene_job(scenes, sources, root, isolation, cover)))
            sandboxes = [job[2][0] for job in jobs]
            cancel = threading.Event()
            with ThreadPoolExecutor(self.workers) as pool:
                futures = [pool.submit(box.run, items, self.limits, seconds, kind == "function", cancel)
                           for kind, _, (box, items, seconds) in jobs]
                try:
                    import whitted.grading.compare  # noqa: F401 -- slow imports, while the children work
                    import whitted.grading.report  # noqa: F401
                    finished = [fut.result() for fut in futures]
                except BaseException:
                    cancel.set()
                    raise
            by_function = {f.id: r for (kind, f, _), r in zip(jobs, finished) if kind == "function"}
            scene_results = next((r for (kind, _, _), r in zip(jobs, finished) if kind == "scenes"), [])
            functions = [self._function_outcome(f, sources, root, data_root, parts, by_function.get(f.id))
                         for f in a.functions]
            scene_outcomes = self._scene_outcomes(scenes, scene_results, data_root)
            seconds = time.perf_counter() - start
            return self._write(functions, scene_outcomes, isolation, seconds, parts)
        finally:
            if not self.keep:
                for box in sandboxes:
                    box.cleanup()
                shutil.rmtree(scratch, ignore_errors=True)
            else:
                self.notes.append(f"kept: {scratch} and the sandboxes {', '.join(str(b.root) for b in sandboxes)}")

    def _function_job(self, f: FunctionSpec, sources, root, data_root, parts, isolation, cover):
        box = Sandbox(package_dir(), isolation, cover, label=testdata.slug(f.function))
        texts, line_map = self.splice([f], sources, root)
        for rel, text in texts.items():
            box.write_module(rel, text)
        box.line_map = line_map
        items, seconds = [], []
        for group in f.groups:
            calls = []
            for part in parts:
                stem = testdata.group_stem(data_root, f, group, part)
                if not testdata.file_of(stem, ".json").is_file():
                    raise InputError(f"no test data for {f.id} group {group!r} ({part}); make the data again", str(data_root))
                calls += testdata.load_calls(stem)
            gid = testdata.slug(group)
            rel = f"in/{gid}"
            testdata.save_calls(box.root / rel, calls)
            items.append({"id": gid, "kind": "unit", "adapter": f.id, "params": str(box.root / f"{rel}.json"),
                          "arrays": str(box.root / f"{rel}.npz")})
            seconds.append(self.limits["function_seconds"])
        return box, items, seconds

    def _scene_job(self, scenes, sources, root, isolation, cover):
        box = Sandbox(package_dir(), isolation, cover, label="scenes")
        texts, line_map = self.splice(list(self.assignment.functions), sources, root)
        for rel, text in texts.items():
            box.write_module(rel, text)
        box.line_map = line_map
        items, seconds = [], []
        for s in scenes:
            paths = scene_files(self.assignment, s)
            for p in paths:
                rel = p.resolve().relative_to(self.assignment.root.resolve())
                box.add_file(f"work/scenes/{rel}", p)
            items.append({"id": f"scene-{s.name}", "kind": "scene",
                          "scene": str(box.root / "work" / "scenes" / Path(s.file)), "overrides": s.overrides})
            seconds.append(self.limits["scene_seconds"])
        return box, items, seconds

    # -- evaluation -------------------------------------------------------------
    def _function_outcome(self, f: FunctionSpec, sources, root, data_root, parts, results) -> FunctionOutcome:
        path, _, problem = sources[f.id]
        shown = (str(path.relative_to(root)) if path is not None and root in path.parents else str(path or ""))
        if problem is not None:
            return FunctionOutcome(f, [GroupOutcome(g, p, False, problem) for g, p in f.groups.items()], problem, shown)
        adapter = adapter_for(f.id)
        outcome = FunctionOutcome(f, [], source=shown)
        for (group, points), result in zip(f.groups.items(), results):
            calls, expected, part_of = [], [], []
            for part in parts:
                stem = testdata.group_stem(data_root, f, group, part)
                c = testdata.load_calls(stem)
                calls += c
                expected += testdata.load_expected(testdata.file_of(stem, ".expected.npz"), len(c))
                part_of += [part] * len(c)
            outcome.groups.append(self._group(adapter, group, points, calls, expected, part_of, result))
        return outcome

    def _group(self, adapter, group, points, calls, expected, part_of, result) -> GroupOutcome:
        rows = [len(next(iter(c["arrays"].values()))) if c["arrays"] else 1 for c in calls]
        cases = {p: {"inputs": sum(r for r, q in zip(rows, part_of) if q == p), "ok": True} for p in dict.fromkeys(part_of)}
        if result.status is None or "calls" not in result.status:
            for c in cases.values():
                c["ok"] = False
            message = result.problem if result.status is None else result.status.get("error", "the test did not run")
            return GroupOutcome(group, points, False, message or "no result", cases, result.seconds)
        status = result.status
        first_problem = None
        for k, (call, exp, part) in enumerate(zip(calls, expected, part_of)):
            r = status["calls"][k] if k < len(status["calls"]) else {"ok": False, "error": "no result"}
            if r.get("ok"):
                try:
                    got = {}
                    for file in sorted(result.folder.glob(f"{k}.*.npy")):
                        got[file.name[len(f"{k}."):-4]] = load_result_array(file)
                    message = verdict(adapter, call, exp, got)
                except Exception as exc:  # noqa: BLE001 -- a result file we cannot use is a failed case
                    message = f"its answer could not be read ({type(exc).__name__}: {exc})"
            else:
                message = str(r.get("error", "failed"))[:2000]
            if message is not None:
                cases[part]["ok"] = False
                if first_problem is None:
                    first_problem = (f"({part} inputs) " if len(cases) > 1 else "") + message
        passed = all(c["ok"] for c in cases.values())
        message = first_problem or ""
        if status.get("too_much_output"):
            passed = False
            start = status.get("printed_start", "")[:300]
            message = (f"printed {status.get('printed', 0) / 1024:.0f} KB, more than the {self.limits['output_kb']:g} KB "
                       f"allowed per test; it starts: {start!r}" + (f"; also: {message}" if message else ""))
        return GroupOutcome(group, points, passed, message, cases, result.seconds)

    def _scene_outcomes(self, scenes, results, data_root) -> list[SceneOutcome]:
        from whitted.grading.compare import Result, compare_files
        from whitted.grading.diagnosis import hard_fail
        from whitted.grading.gradescope import Points
        from whitted.grading.report import format_table, write_report

        points = Points(default=0.0, warn_credit=self.assignment.warn_credit,
                        scenes={s.name: s.points for s in scenes})
        outcomes = []
        for s, result in zip(scenes, results):
            ref = data_root / "references" / f"{s.name}.npy"
            if not ref.is_file():
                raise InputError(f"no reference image for scene {s.name!r} in the test data", str(data_root))
            thresholds = self.assignment.thresholds_of(s)
            folder = self.out_dir / "scenes" / s.name
            folder.mkdir(parents=True, exist_ok=True)
            problem = result.problem
            image_path = None
            if problem is None and result.status is not None:
                if result.status.get("ok"):
                    try:
                        image = load_result_array(result.folder / "image.npy")
                        if image.dtype.kind not in "fiu" or image.ndim != 3:
                            raise ValueError(f"the render is an array of {image.dtype} with shape {image.shape}")
                        image_path = folder / "render.npy"
                        np.save(image_path, image.astype(np.float32))
                    except Exception as exc:  # noqa: BLE001
                        problem = f"the render could not be read ({exc})"
                else:
                    problem = "the render failed: " + str(result.status.get("error", "?"))[:2000]
                if result.status.get("too_much_output"):
                    problem = (f"printed {result.status.get('printed', 0) / 1024:.0f} KB while rendering, more than the "
                               f"{self.limits['output_kb']:g} KB allowed")
                    image_path = None
            diff = None
            if image_path is not None:
                try:
                    with warnings.catch_warnings():  # e.g. numpy's RankWarning from the gamma fit of a wild image
                        warnings.simplefilter("ignore")
                        diff = compare_files(image_path, ref, thresholds)
                except Exception as exc:  # noqa: BLE001 -- a bug in the grader must not stop the grading
                    problem = f"the image grader failed on this render ({type(exc).__name__}: {exc})"
            if diff is None:
                diff = Result("(no image)", str(ref), thresholds, hard_fail(problem or "no image"))
            write_report(diff, folder, title=f"{self.assignment.title}: {s.name}")
            if image_path is None:  # show the reference on its own
                from whitted.grading.metrics import encode
                from whitted.grading.report import write_png

                write_png(folder / "reference.png", encode(np.load(ref)))
            # the table without its last line (file paths of the staff's folders), and none for a missing image
            table = "\n".join(line for line in format_table(diff).splitlines()[1:] if not line.startswith("  (test "))
            outcomes.append(SceneOutcome(s, diff.verdict, diff.reason, points.score(s.name, diff.verdict),
                                         table.strip("\n") if image_path is not None else "",
                                         f"scenes/{s.name}/report.html", result.seconds))
        return outcomes

    # -- output -------------------------------------------------------------------
    def _write(self, functions, scenes, isolation: Isolation, seconds, parts) -> dict:
        from whitted.grading.gradescope import Points, results_json, schema_problems

        a = self.assignment
        points = Points(default=0.0, warn_credit=a.warn_credit, scenes={s.spec.name: s.spec.points for s in scenes})
        scene_rows = [{"scene": s.spec.name, "verdict": s.verdict, "reason": s.reason, "table": s.table} for s in scenes]
        results = results_json(scene_rows, points, seconds)
        for test, s in zip(results["tests"], scenes):
            test["name"] = f"scene {s.spec.name}"
            if not s.spec.visible:
                test["visibility"] = "after_published"
        function_tests = []
        for f in functions:
            test = {"name": f"{f.spec.function} ({f.spec.module})", "score": f.score, "max_score": f.spec.points,
                    "output": function_text(f), "visibility": "visible",
                    "status": "passed" if f.score >= f.spec.points else "failed"}
            function_tests.append(test)
        results["tests"] = function_tests + results["tests"]
        for number, test in enumerate(results["tests"], start=1):
            test["number"] = str(number)
        results["score"] = round(sum(t["score"] for t in results["tests"]), 6)
        results["output"] = (f"{a.title}: {results['score']:g} of {a.max_score if 'hidden' in parts else visible_max(a):g} "
                             f"points ({'visible and hidden' if 'hidden' in parts else 'visible'} tests).\n"
                             + "\n".join(f"sandbox: {line}" for line in isolation.lines(self.limits)))
        problems = schema_problems(results)
        if problems:  # a bug here, not the student's
            raise RuntimeError(f"results.json would break Gradescope's format: {problems}")
        (self.out_dir / "results.json").write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
        text = report_text(a, functions, scenes, isolation, self.limits, seconds, results["score"], parts, self.notes)
        (self.out_dir / "report.txt").write_text(text)
        (self.out_dir / "report.html").write_text(report_html(a, functions, scenes, isolation, self.limits, seconds,
                                                              results["score"], parts, self.notes))
        return {"score": results["score"], "max_score": a.max_score if "hidden" in parts else visible_max(a),
                "seconds": round(seconds, 2), "results": results, "text": text, "isolation": isolation.to_dict(),
                "functions": {f.spec.id: {"score": f.score, "groups": {g.name: g.passed for g in f.groups},
                                          "messages": {g.name: g.message for g in f.groups}} for f in functions},
                "scenes": {s.spec.name: {"score": s.score, "verdict": s.verdict, "reason": s.reason} for s in scenes}}


def visible_max(a: Assignment) -> float:
    return round(sum(f.points for f in a.functions) + sum(s.points for s in a.scenes if s.visible), 6)


def function_text(f: FunctionOutcome) -> str:
    lines = [f"{f.score:g} / {f.spec.points:g} points" + (f" -- {f.source}" if f.source else "")]
    if f.problem:
        lines.append(f"could not be tested: {f.problem}")
    adapter = adapter_for(f.spec.id)
    for g in f.groups:
        cases = " + ".join(f"{c['inputs']} {part}" for part, c in g.cases.items())
        mark = "passed" if g.passed else "FAILED"
        lines.append(f"  {mark}  {g.name} ({g.score:g}/{g.points:g}): {adapter.group(g.name).what}"
                     + (f" [{cases} inputs]" if cases else ""))
        if not g.passed and g.message and not f.problem:
            lines += ["          " + line for line in g.message.splitlines()]
    return "\n".join(lines)


def report_text(a, functions, scenes, isolation, limits, seconds, score, parts, notes) -> str:
    total = a.max_score if "hidden" in parts else visible_max(a)
    lines = [f"{a.title}: {score:g} / {total:g} points  ({seconds:.1f} s)", ""]
    for f in functions:
        lines += [f"{f.spec.function} ({f.spec.module})", function_text(f), ""]
    for s in scenes:
        lines.append(f"scene {s.spec.name}: {s.verdict}, {s.score:g} / {s.spec.points:g} -- {s.reason}"
                     + ("" if s.spec.visible else " [hidden scene]"))
        lines.append(f"  report: {s.report}")
    lines += ["", "sandbox:"] + [f"  {line}" for line in isolation.lines(limits)] + [f"note: {n}" for n in notes]
    return "\n".join(lines) + "\n"


def report_html(a, functions, scenes, isolation, limits, seconds, score, parts, notes) -> str:
    from whitted.grading.report import STYLE

    e = html.escape
    total = a.max_score if "hidden" in parts else visible_max(a)
    rows = ""
    for f in functions:
        adapter = adapter_for(f.spec.id)
        groups = "".join(
            f'<tr><td class="{"PASS" if g.passed else "FAIL"}">{"passed" if g.passed else "FAILED"}</td>'
            f"<td>{e(g.name)}</td><td>{g.score:g} / {g.points:g}</td><td>{e(adapter.group(g.name).what)}</td>"
            f"<td><pre>{e(g.message)}</pre></td></tr>" for g in f.groups)
        rows += (f"<h2>{e(f.spec.function)} <small>({e(f.spec.module)})</small>: {f.score:g} / {f.spec.points:g}</h2>"
                 + (f"<p><b>Could not be tested:</b> {e(f.problem)}</p>" if f.problem else "")
                 + f"<p>Lecture: {e(f.spec.lecture)}</p>"
                 + f"<table><tr><th></th><th>group</th><th>points</th><th>checks</th><th>first problem</th></tr>{groups}</table>")
    figures = ""
    for s in scenes:
        folder = f"scenes/{s.spec.name}"
        pics = "".join(f'<figure><img src="{folder}/{name}.png" width="192" alt="{name}"><figcaption>{name}</figcaption></figure>'
                       for name in ("test", "reference", "difference", "bad_pixels"))
        figures += (f'<h2>scene {e(s.spec.name)}: <span class="verdict {s.verdict}">{s.verdict}</span> {s.score:g} / '
                    f'{s.spec.points:g}{"" if s.spec.visible else " (hidden scene)"}</h2><p>{e(s.reason)} '
                    f'(<a href="{e(s.report)}">full diff report</a>)</p><div>{pics}</div>')
    sandbox = "".join(f"<li>{e(line)}</li>" for line in isolation.lines(limits) + [f"note: {n}" for n in notes])
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{e(a.title)}</title><style>{STYLE} pre {{ white-space: pre-wrap; margin: 0; }}</style></head>
<body><h1>{e(a.title)}: {score:g} / {total:g} points</h1>
<p>{'Visible and hidden tests' if 'hidden' in parts else 'Visible tests only (the official grade adds hidden tests)'}; graded in {seconds:.1f} s.</p>
{rows}{figures}
<h2>Sandbox</h2><ul>{sandbox}</ul>
</body></html>
"""


def grade_submission(submission, spec, out_dir, **options) -> dict:
    return Grader(Path(submission), Path(spec), Path(out_dir), **options).run()
