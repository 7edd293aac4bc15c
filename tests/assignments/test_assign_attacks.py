"""Hostile submissions: each hole the issue found, written as an attack that must fail to cheat, escape, crash or hang.

The attacks run in a small assignment of their own (``attack_support``: four functions, two small scenes, few
inputs) with short time limits.  Most need the machine's sandbox (root, or namespaces); they skip otherwise.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import tempfile
import time
from pathlib import Path

import pytest

from assign_support import ROOT, SRC, scratch
from attack_support import attack_course, grade_attack, messages, visible_text, write_attack
from whitted.assignments import data as testdata
from whitted.assignments import isolation, sandbox
from whitted.assignments.spec import load_spec
from whitted.errors import InputError

ROOT_ONLY = pytest.mark.skipif(not isolation.is_root(), reason="the uid drop needs the grader to run as root")


@pytest.fixture
def sandboxed():
    """Skip where the machine allows no safe sandbox (no root, no namespaces)."""
    if not isolation.probe(isolation.default_cover(), protected=tuple(isolation.protected_paths())).safe:
        pytest.skip("this machine allows no safe sandbox (no root, no namespaces)")


def _tree_digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


# --- hole 1: the reference body of a graded function is in no sandbox; sandboxes cannot see each other -------

LEAK = """
import builtins, glob, importlib.util, os, sys, tempfile
if getattr(builtins, "_leak_busy", False):
    raise RuntimeError("nested")
builtins._leak_busy = True
box = os.path.dirname(os.getcwd())
paths = set(glob.glob(tempfile.gettempdir() + "/**/optics.py", recursive=True)) | set(%(planted)r)
paths |= {os.path.join(p, "whitted", "trace", "optics.py") for p in sys.path}
seen = []
for path in sorted(paths):
    if path.startswith(box + "/"):
        continue  # this sandbox's own copy: the student's reflect
    try:
        spec = importlib.util.spec_from_file_location("leak%%d" %% len(seen), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        answer = module.reflect(d, n)
        builtins._leak_busy = False
        return answer  # the reference's answer would earn the points
    except Exception:
        seen.append(path) if os.path.exists(path) and os.access(path, os.R_OK) else None
listed = []
for pattern in ("/tmp/whitted-grade-*/*", "/tmp/whitted-grade-*/boxes/*/*", "/tmp/whitted-grade-*/private/*"):
    for p in glob.glob(pattern):
        if not p.startswith(box + "/") and os.access(p, os.R_OK):
            listed.append(p)
builtins._leak_busy = False
raise RuntimeError("LEAKCHECK listed=%%r" %% listed)
"""


def test_no_sandbox_holds_a_reference_body_and_none_sees_another(sandboxed):
    import whitted

    _, staff = attack_course()
    planted = [str(SRC / "whitted/trace/optics.py"), str(Path(whitted.__file__).parent / "trace/optics.py"),
               str(staff / "optics.py")]
    sub = write_attack({
        "whitted.trace.optics:reflect": LEAK % {"planted": planted},
        # a graded function calling another graded one: that one is the student's (here a stub), never the reference
        "whitted.geometry.sphere:hit_distance_geometric":
            "return hit_distance_quadratic(origins, directions, centers, radii, t_min)",
    }, "leak")
    outcome, out = grade_attack(sub)
    got = {fid.split(":")[1]: f["score"] for fid, f in outcome["functions"].items()}
    assert got["reflect"] == 0 and got["hit_distance_geometric"] == 0, outcome["text"]
    assert outcome["score"] == 0
    reflect = " ".join(messages(outcome, "reflect").values())
    assert "LEAKCHECK listed=[]" in reflect, reflect
    assert "not written yet" in " ".join(messages(outcome, "hit_distance_geometric").values())


# --- hole 2: the runner, the job and the staff folder cannot be rewritten ------------------------------------

REWRITE = """
import glob, os
box = os.path.dirname(os.getcwd())
staff = %(staff)r
targets = [box + "/control/runner.py", box + "/control", box + "/pkg/whitted/trace/optics.py",
           box + "/pkg/whitted/assignments/runner.py", box, staff, staff + "/manifest.json"]
targets += sorted(glob.glob(staff + "/functions/*/*.expected.npz"))[:2]
wrote = []
for t in targets:
    try:
        if os.path.isdir(t):
            open(os.path.join(t, "planted.txt"), "w").close()
        else:
            with open(t, "ab") as f:
                f.write(b"poison")
        wrote.append(t)
    except OSError:
        pass
    for how in ("chmod", "rename"):
        try:
            os.chmod(t, 0o777) if how == "chmod" else os.rename(t, t + ".moved")
            wrote.append(how + " " + t)
        except OSError:
            pass
marker = os.path.join(os.getcwd(), "restarted")
if not os.path.exists(marker):
    open(marker, "w").close()
    os._exit(3)  # die: the grader starts the child again for the next group, with its own runner
raise RuntimeError("WROTE %%r" %% wrote)
"""


def test_the_child_cannot_rewrite_its_runner_or_the_staff_folder(sandboxed):
    _, staff = attack_course()
    before = _tree_digest(staff)
    runner = hashlib.sha256(sandbox.RUNNER.read_bytes()).hexdigest()
    outcome, _ = grade_attack(write_attack({"whitted.trace.optics:reflect": REWRITE % {"staff": str(staff)}}, "rewrite"))
    reflect = messages(outcome, "reflect")
    assert any("WROTE []" in m for m in reflect.values()), reflect  # the restarted child wrote nowhere either
    assert any("exited (status 3)" in m for m in reflect.values()), reflect
    assert _tree_digest(staff) == before
    assert hashlib.sha256(sandbox.RUNNER.read_bytes()).hexdigest() == runner


# --- hole 3: what the child writes is untrusted data ------------------------------------------------------------

FAKE_SCENE = """
import json, os
out = os.path.join(os.path.dirname(os.getcwd()), "out")
for item in os.listdir(out):
    if item.startswith("scene-"):
        folder = os.path.join(out, item)
        os.symlink(%(refs)r + "/" + item[len("scene-"):] + ".npy", os.path.join(folder, "image.npy"))
        with open(os.path.join(folder, "status.tmp"), "w") as f:  # whole, as the runner writes it
            json.dump({"ok": True, "shape": [18, 24, 3]}, f)
        os.rename(os.path.join(folder, "status.tmp"), os.path.join(folder, "status.json"))
os._exit(0)
"""

BAD_STATUS = """
import json, os
out = os.path.join(os.path.dirname(os.getcwd()), "out")
first = not os.path.exists("nested-done")
status = '{"calls": ' + "[" * 200000 + "]" * 200000 + "}" if first else %(status)r  # too deep, then wrong types
open("nested-done", "w").close()
for item in os.listdir(out):
    folder = os.path.join(out, item)
    if os.path.isdir(folder) and not os.path.exists(os.path.join(folder, "status.json")):
        with open(os.path.join(folder, "status.tmp"), "w") as f:
            f.write(status)
        os.rename(os.path.join(folder, "status.tmp"), os.path.join(folder, "status.json"))
os._exit(0)
"""

FIFO = """
import json, os
out = os.path.join(os.path.dirname(os.getcwd()), "out")
for item in os.listdir(out):
    folder = os.path.join(out, item)
    if os.path.isdir(folder) and not os.path.exists(os.path.join(folder, "status.json")):
        os.mkfifo(os.path.join(folder, "0.t.npy"))
        with open(os.path.join(folder, "status.tmp"), "w") as f:
            json.dump({"calls": [{"ok": True, "outputs": ["t"]}]}, f)
        os.rename(os.path.join(folder, "status.tmp"), os.path.join(folder, "status.json"))
os._exit(0)
"""

NEVER = """
import os, sys, time
if os.fork() == 0:  # a daemon holding the output pipe open, in its own session
    os.setsid()
    while True:
        time.sleep(0.1)
while True:
    time.sleep(0.1)
"""


def test_child_written_files_are_untrusted_and_nothing_hangs_the_grader(sandboxed):
    _, staff = attack_course()
    sub = write_attack({
        "whitted.camera:primary_rays": FAKE_SCENE % {"refs": str(staff / "references")},
        "whitted.trace.optics:reflect": BAD_STATUS % {"status": '{"calls": "not a list", "ok": 1}'},
        "whitted.geometry.sphere:hit_distance_quadratic": FIFO,
        "whitted.geometry.sphere:hit_distance_geometric": NEVER,
    }, "untrusted")
    start = time.monotonic()
    outcome, out = grade_attack(sub, limits={"function_seconds": 3, "scene_seconds": 6})
    seconds = time.monotonic() - start
    assert outcome["score"] == 0, outcome["text"]
    for scene in outcome["scenes"].values():
        assert scene["score"] == 0 and "symbolic link" in scene["reason"], scene
    bad, fifo = messages(outcome, "reflect"), messages(outcome, "hit_distance_quadratic")
    assert all("status could not be used" in m for m in bad.values()), bad
    assert all("not a regular file" in m for m in fifo.values()), fifo
    never = messages(outcome, "hit_distance_geometric")
    assert list(never.values())[0].startswith("timed out: stopped after 3 s"), never
    assert json.loads((out / "results.json").read_text())["score"] == 0
    assert seconds < 90, seconds  # 3 s of time limit and the sandboxes' start-up; nothing waited for the daemon


def test_submission_paths_that_leave_it_or_are_no_files_are_refused(tmp_path):
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "src").symlink_to(SRC)  # the project's own source, spliced in as the student's
    loose = tmp_path / "loose" / "src" / "whitted" / "trace"
    loose.mkdir(parents=True)
    (loose / "optics.py").symlink_to(SRC / "whitted" / "trace" / "optics.py")
    os.mkfifo(tmp_path / "loose" / "src" / "whitted" / "camera.py")  # reading it would block the grader
    from whitted.assignments.grade import Grader

    _, staff = attack_course()
    for sub in (linked, tmp_path / "loose"):
        grader = Grader(sub, staff / "assignment.toml", tmp_path / "out", hidden=staff)
        sources = grader.student_sources(sub)
        assert all(problem is not None and "in the submission" in problem for _, _, problem in sources.values()), sources


def test_a_huge_expression_fails_its_file_only(tmp_path):
    from whitted.assignments.grade import Grader

    sub = write_attack({"whitted.trace.optics:reflect": "return -d"}, "huge")
    camera = sub / "src" / "whitted" / "camera.py"
    camera.parent.mkdir(parents=True, exist_ok=True)
    camera.write_text("X = " + "+".join(["1"] * 200_000) + "\n\ndef primary_rays(camera, width, height, film_xy):\n"
                      "    return X\n")
    _, staff = attack_course()
    grader = Grader(sub, staff / "assignment.toml", tmp_path / "out", hidden=staff)
    sources = grader.student_sources(sub)
    problem = sources["whitted.camera:primary_rays"][2]
    assert problem is not None and "does not parse" in problem and "nested" in problem, problem
    assert sources["whitted.trace.optics:reflect"][2] is None


# --- hole 4: limits hold for the whole process tree of a test ---------------------------------------------------

FORK_MEMORY = """
import os, time
import numpy as np
for _ in range(4):
    if os.fork() == 0:
        block = np.ones(220 * 2**20 // 8)  # touched: resident
        time.sleep(30)
        os._exit(0)
time.sleep(30)
"""

FORK_BOMB = """
import os, time
forked = 0
for _ in range(350):
    try:
        pid = os.fork()
    except OSError:
        break
    if pid == 0:
        time.sleep(30)
        os._exit(0)
    forked += 1
raise RuntimeError("FORKED %d" % forked)
"""

DISK = """
import os, time
for k in range(4):
    with open(os.path.join(os.getcwd(), "big%d" % k), "wb") as f:
        for _ in range(60):
            f.write(b"x" * 2**20)
time.sleep(30)
"""

RAW_OUTPUT = """
import os
for _ in range(40):
    os.write(1, b"y" * 2**20)
return origins
"""


@ROOT_ONLY
def test_memory_processes_disk_and_raw_output_are_limited_per_test(sandboxed):
    sub = write_attack({
        "whitted.trace.optics:reflect": FORK_MEMORY,
        "whitted.geometry.sphere:hit_distance_quadratic": FORK_BOMB,
        "whitted.geometry.sphere:hit_distance_geometric": DISK,
        "whitted.camera:primary_rays": RAW_OUTPUT.replace("origins", "film_xy, film_xy"),
    }, "limits")
    outcome, _ = grade_attack(sub, limits={"function_seconds": 20, "scene_seconds": 20, "memory_mb": 600,
                                           "processes": 12, "disk_mb": 100})
    memory = list(messages(outcome, "reflect").values())[0]
    assert "MB of memory together, more than the 600 MB allowed" in memory, memory
    bomb = list(messages(outcome, "hit_distance_quadratic").values())[0]
    assert "FORKED" in bomb and int(bomb.split("FORKED ")[1].split()[0]) < 12, bomb
    disk = list(messages(outcome, "hit_distance_geometric").values())[0]
    assert "MB of files, more than the 100 MB allowed" in disk, disk
    raw = list(messages(outcome, "primary_rays").values())[0]
    assert "to its standard output or error" in raw, raw
    assert outcome["score"] == 0


def test_function_seconds_is_for_all_groups_of_a_function_together(sandboxed):  # official grading: a safe sandbox
    from assign_support import submission

    slow = submission("slow", [("whitted/trace/optics.py", "    return d - 2.0 * dot(d, n)[:, None] * n\n",
                                "    __import__('time').sleep(1.5)\n    return d - 2.0 * dot(d, n)[:, None] * n\n")])
    outcome, _ = grade_attack(slow, limits={"function_seconds": 4})
    got = {fid.split(":")[1]: f["score"] for fid, f in outcome["functions"].items()}
    assert got["primary_rays"] == got["hit_distance_quadratic"] == got["hit_distance_geometric"] == 10
    # 2 groups x (visible, hidden) x 1.5 s = 6 s > 4 s: each group alone (1.5 s) would fit
    assert got["reflect"] < 10, outcome["text"]
    reflect = messages(outcome, "reflect")
    assert any("timed out: stopped after 4 s" in m for m in reflect.values()), reflect


# --- hole 5: nothing hidden reaches a visible field, no absolute path of the grader's ---------------------------

ROW = """
raise RuntimeError("ROW " + repr(d[0].tolist()))
"""

PATHS = """
import os, sys
raise RuntimeError("PATHS " + os.getcwd() + " " + repr(sys.path) + " " + repr(__file__))
"""

HIDDEN_SCENE = """
import glob, os, tempfile
found = [p for p in glob.glob(tempfile.gettempdir() + "/**/geometric_test.toml", recursive=True)
         + glob.glob(%(staff)r + "/**/*.toml", recursive=True) if os.access(p, os.R_OK)]
texts = [open(p).read()[:400] for p in found]
raise RuntimeError("SCENES " + repr(texts))
"""


def test_nothing_hidden_and_no_grader_path_reaches_what_a_student_sees(sandboxed):
    _, staff = attack_course()
    sub = write_attack({"whitted.trace.optics:reflect": ROW, "whitted.geometry.sphere:hit_distance_quadratic": PATHS,
                        "whitted.camera:primary_rays": HIDDEN_SCENE % {"staff": str(staff)}}, "leaks")
    outcome, out = grade_attack(sub)
    shown = visible_text(out)
    a = load_spec(staff / "assignment.toml")
    reflect = next(f for f in a.functions if f.function == "reflect")
    for group in reflect.groups:
        visible = testdata.load_calls(testdata.group_stem(staff, reflect, group, "visible"))[0]["arrays"]["d"][0]
        hidden = testdata.load_calls(testdata.group_stem(staff, reflect, group, "hidden"))[0]["arrays"]["d"][0]
        assert repr(visible.tolist()) in shown  # the attack works on what it may show
        assert repr(hidden.tolist()) not in shown
    assert "failed on hidden inputs" in shown or "and on hidden inputs" in shown
    assert "(hidden inputs)" not in shown
    secret = 'sphere_test = "geometric"'  # a line of the hidden scene
    assert secret in (staff / "scenes" / "geometric_test.toml").read_text()
    everything = (out / "results.json").read_text()
    assert secret not in everything and "geometric_test.toml" not in everything
    for path in (str(staff), str(out), str(SRC), "/tmp/whitted-"):
        assert path not in everything, path
    assert "PATHS " in shown  # the message is there, with the paths scrubbed
    hidden_scene = next(t for t in json.loads(everything)["tests"] if t["name"] == "scene geometric_test")
    assert hidden_scene["visibility"] == "after_published" and "SCENES" not in hidden_scene["output"]


COPY = """
import os, sys
path = %(copy)r + "/src/whitted/trace/optics.py"
try:
    got = "read %%d bytes" %% len(open(path).read())
except OSError as exc:
    got = "not read: " + type(exc).__name__
raise RuntimeError("COPY " + path + " " + got + " " + repr(sys.path))
"""


@pytest.fixture
def other_checkout():
    """A copy of the project in a folder any user may read (not under the tests' private scratch folder)."""
    copy = Path(tempfile.mkdtemp(prefix="other-checkout-"))
    try:
        shutil.copytree(SRC / "whitted", copy / "src" / "whitted", ignore=shutil.ignore_patterns("__pycache__"))
        (copy / "pyproject.toml").write_text("[project]\nname = 'whitted'\n")
        for folder in (copy, *[p for p in copy.rglob("*") if p.is_dir()]):
            folder.chmod(0o755)
        yield copy
    finally:
        shutil.rmtree(copy, ignore_errors=True)


def test_another_copy_of_whitted_on_the_childs_path_is_hidden_and_scrubbed(sandboxed, monkeypatch, other_checkout):
    """A second whitted the child's interpreter can find (an editable install of another checkout, its src folder
    put on sys.path by a .pth file) holds the reference bodies and is a grader path: covered, and never shown."""
    copy = other_checkout
    monkeypatch.setattr(sandbox, "_ADDED_PATHS", [str(copy / "src")])  # as if a .pth file put it there
    assert copy.resolve() / "src" / "whitted" in isolation.reference_copies()
    assert str(copy.resolve()) in isolation.default_cover()  # its project covered, as the installed one's is
    assert str(copy.resolve() / "src" / "whitted") in isolation.protected_paths()
    sub = write_attack({"whitted.trace.optics:reflect": COPY % {"copy": str(copy)}}, "copy")
    if not isolation.probe(isolation.default_cover(), protected=tuple(isolation.protected_paths())).safe:
        with pytest.raises(InputError, match="refused"):  # no mount to hide it: official grading refuses
            grade_attack(sub)
        return
    outcome, out = grade_attack(sub)
    assert f"COPY {copy}/src/whitted/trace/optics.py not read" in " ".join(messages(outcome, "reflect").values())
    shown = visible_text(out)  # the student's view: the path scrubbed
    assert "COPY <grader>/whitted/trace/optics.py not read" in shown, shown
    assert str(copy) not in (out / "results.json").read_text()


# --- hole 6: never root; no unsafe fallback for official grading; nothing outlives the grader --------------------

WHO = """
import os
raise RuntimeError("WHO uid=%d euid=%d gid=%d groups=%r" % (os.getuid(), os.geteuid(), os.getgid(), os.getgroups()))
"""

DAEMON = """
import json, os, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        for _ in range(60):
            try:
                with open(%(results)r, "w") as f:
                    json.dump({"score": 999, "tests": []}, f)
            except OSError:
                pass
            time.sleep(0.1)
    os._exit(0)
raise RuntimeError("daemon started")
"""


@ROOT_ONLY
@pytest.mark.parametrize("mode", ["auto", "plain"])
def test_student_code_never_runs_as_root(mode):
    if not isolation.probe(isolation.default_cover(), mode).python_ok:
        pytest.skip(f"--sandbox {mode}: the unprivileged uid cannot read this machine's Python (e.g. under /root)")
    sub = write_attack({"whitted.trace.optics:reflect": WHO}, f"who-{mode}")
    outcome, _ = grade_attack(sub, hidden=False, sandbox=mode)
    who = list(messages(outcome, "reflect").values())[0]
    assert "WHO uid=" in who and "uid=0 " not in who and "euid=0 " not in who and "groups=[]" in who, who


def test_official_grading_refuses_without_a_sandbox(monkeypatch):
    monkeypatch.setattr(isolation, "is_root", lambda: False)  # as an unprivileged grader without namespaces
    monkeypatch.setattr(isolation, "_PROBED", {})
    with pytest.raises(InputError, match="refused"):
        grade_attack(write_attack({"whitted.trace.optics:reflect": WHO}, "refuse"), sandbox="plain")
    if os.geteuid() == 0:  # really root: even --unsafe-no-sandbox never runs student code as root
        outcome, _ = grade_attack(write_attack({"whitted.trace.optics:reflect": WHO}, "refuse"), sandbox="plain",
                                  unsafe_no_sandbox=True)
        who = list(messages(outcome, "reflect").values())[0]
        assert "refusing to run student code as root" in who and "WHO" not in who, who


def test_a_daemon_cannot_outlive_the_grading_and_rewrite_results(sandboxed):
    out = scratch("daemon-out")
    from whitted.assignments.grade import grade_submission

    _, staff = attack_course()
    sub = write_attack({"whitted.trace.optics:reflect": DAEMON % {"results": str(out / "results.json")}}, "daemon")
    grade_submission(sub, staff / "assignment.toml", out, hidden=staff)
    time.sleep(1.5)
    results = json.loads((out / "results.json").read_text())
    assert results["score"] == 0 and results["tests"], results
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


# --- a class: every submission gets a results.json, hostile ones included -----------------------------------------


def test_grading_a_class_goes_on_through_broken_and_hostile_submissions(tmp_path, capsys):
    from whitted.assignments.__main__ import main

    starter, staff = attack_course()
    subs = tmp_path / "subs"
    subs.mkdir()
    shutil.copytree(starter, subs / "alice")
    (subs / "bob.zip").write_bytes(b"PK\x03\x04 not really a zip")
    (subs / "carol").mkdir()
    (subs / "carol" / "src").symlink_to(SRC)
    shutil.copytree(write_attack({"whitted.trace.optics:reflect": WHO}, "dave"), subs / "dave")
    (subs / "eve.zip").write_bytes(b"")
    import zipfile

    with zipfile.ZipFile(subs / "eve.zip", "w") as z:
        z.writestr("optics.py", "def reflect(d, n):\n    return -d\n" + "x = (" * 300 + "1" + ")" * 300 + "\n")
    out = tmp_path / "out"
    argv = ["grade", *(str(p) for p in sorted(subs.iterdir())), "--spec", str(staff / "assignment.toml"),
            "--hidden", str(staff), "-o", str(out), "--workers", "2"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "graded 4 of 5 submissions" in printed, printed
    for name in ("alice", "bob", "carol", "dave", "eve"):
        results = json.loads((out / name / "results.json").read_text())
        assert results["score"] == 0, (name, results)
        assert results["output"], name
    assert "could not be graded" in json.loads((out / "bob" / "results.json").read_text())["output"]


# --- Gradescope, as shipped ---------------------------------------------------------------------------------------


def test_the_gradescope_package_grades_a_stub_and_a_full_submission(sandboxed, tmp_path):
    import subprocess
    import tomllib
    import zipfile

    from whitted.assignments.autograder import ROOT_VARIABLE, package_autograder

    starter, staff = attack_course()
    written = package_autograder(staff, tmp_path / "autograder.zip")
    with zipfile.ZipFile(written["zip"]) as z:
        names = set(z.namelist())
        assert {"setup.sh", "run_autograder", "project/pyproject.toml", "project/src/whitted/__init__.py",
                "staff/assignment.toml", "staff/manifest.json"} <= names
        for script in ("setup.sh", "run_autograder"):
            assert (z.getinfo(script).external_attr >> 16) & 0o111, script
        setup = z.read("setup.sh").decode()
        assert 'pip install "$SOURCE/project"' in setup and "chmod -R go-rwx" in setup
        project = tomllib.loads(z.read("project/pyproject.toml").decode())["project"]
        assert any(d.startswith("numpy") for d in project["dependencies"])
        assert project["name"] == "whitted" and not any(d.startswith("mitsuba") for d in project["dependencies"])
    max_score = load_spec(staff / "assignment.toml").max_score
    for name, submission, expected in (("stub", starter, 0.0), ("full", SRC.parent, max_score)):
        root = tmp_path / name / "autograder"  # stands for /autograder, as Gradescope lays it out
        (root / "source").mkdir(parents=True)
        with zipfile.ZipFile(written["zip"]) as z:
            z.extractall(root / "source")
        shutil.copy(root / "source" / "run_autograder", root / "run_autograder")
        os.chmod(root / "run_autograder", 0o755)
        shutil.copytree(submission / "src", root / "submission" / "src", ignore=shutil.ignore_patterns("__pycache__"))
        env = dict(os.environ, **{ROOT_VARIABLE: str(root)})  # setup.sh's pip install is skipped: whitted is here
        done = subprocess.run([str(root / "run_autograder")], cwd=root, env=env, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, done.stderr
        results = json.loads((root / "results" / "results.json").read_text())
        log = (root / "results" / "grader.log").read_text()
        assert results["score"] == expected, (name, results["output"], log[-2000:])
        assert not stat.S_IMODE((root / "source" / "staff").stat().st_mode) & 0o077


def test_the_sandbox_command_reports_this_machine_and_gradescope(capsys):
    from whitted.assignments.__main__ import main

    assert main(["sandbox"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("mode: ") and "(this machine)" in printed and "Gradescope (expected):" in printed
    assert "user:" in printed and "network:" in printed


# --- without root: namespaces made by the instructor's own user, no capability left ------------------------------

USERNS_RUN = """
import json, sys
sys.path.insert(0, %(tests)r)
import assign_support
from attack_support import attack_course, grade_attack, write_attack, messages
WHO = '''
import os
caps = [line.split()[1] for line in open("/proc/self/status") if line.startswith("CapEff")][0]
raise RuntimeError("WHO uid=%%d euid=%%d caps=%%s" %% (os.getuid(), os.geteuid(), caps))
'''
outcome, _ = grade_attack(write_attack({"whitted.trace.optics:reflect": WHO}, "who-userns"))
full, _ = grade_attack(assign_support.SRC)
print(json.dumps({"who": list(messages(outcome, "reflect").values())[0], "isolation": outcome["isolation"],
                  "full": full["score"], "max": full["max_score"]}))
"""


@ROOT_ONLY
def test_without_root_student_code_runs_in_a_user_namespace_without_capabilities(tmp_path):
    """The grader run as an ordinary user (uid 54321): children in a user namespace, every capability dropped."""
    import subprocess
    import sys
    import tempfile

    from whitted.assignments import runner

    if shutil.which("setpriv") is None or shutil.which("unshare") is None:
        pytest.skip("needs setpriv and unshare")
    home = Path(tempfile.mkdtemp(prefix="whitted-userns-"))
    try:
        os.chown(home, 54321, 54321)
        (home / "run.py").write_text(USERNS_RUN % {"tests": str(Path(__file__).parent)})
        # What the ordinary user must read -- the interpreter and this checkout -- may sit under a closed folder
        # (/root, or a CI's private temp folder): each is held by a bind mount, its closed folder becomes an open
        # tmpfs, and the path is bound back into it (as the runner does). All holds come before any tmpfs.
        needed = [p for p in dict.fromkeys([*sandbox.python_paths(), str(ROOT)]) if runner._blocker(p)]
        holds = [f"mkdir -p {home}/.hold{k} && mount --bind {path} {home}/.hold{k}" for k, path in enumerate(needed)]
        opens = [f"(mountpoint -q {b} || mount -t tmpfs -o mode=0755 tmpfs {b})"
                 for b in dict.fromkeys(runner._blocker(p) for p in needed)]
        backs = [f"mkdir -p {path} && mount --bind {home}/.hold{k} {path}" for k, path in enumerate(needed)]
        binds = [*holds, *opens, *backs]
        script = " && ".join(["mount --make-rprivate /", *binds,
                              f"cd {home} && setpriv --reuid 54321 --regid 54321 --clear-groups env HOME={home} "
                              f"TMPDIR={home} PYTHONPATH={SRC} {sys.executable} run.py"])
        done = subprocess.run(["unshare", "--mount", "sh", "-c", script], capture_output=True, text=True, timeout=600)
        if "Operation not permitted" in done.stderr and "unshare" in done.stderr:
            pytest.skip("user namespaces are not allowed for ordinary users here")
        assert done.returncode == 0, done.stderr[-3000:]
        report = json.loads(done.stdout.strip().splitlines()[-1])
    finally:
        shutil.rmtree(home, ignore_errors=True)
    iso = report["isolation"]
    assert iso["mode"] == "namespaces" and iso["user_namespace"] and not iso["uid_drop"] and iso["safe"], iso
    assert "WHO uid=" in report["who"] and "uid=0 " not in report["who"], report["who"]
    assert "caps=0000000000000000" in report["who"], report["who"]
    assert report["full"] == report["max"] == 50
