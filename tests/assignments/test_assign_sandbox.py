"""Student code misbehaving: hangs, memory, megabytes of output, garbage, crashes, the network, hidden files.

Each costs only its own test, with a clear message, and the grading goes on.
Time limits here are short (the machine may be loaded: the healthy tests
take well under a second each).
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from assign_support import full_marks, grade, made, scores, submission
from whitted.assignments.isolation import default_cover, probe

SPHERE = "whitted/geometry/sphere.py"
HANG = (SPHERE, "    a = dot(directions, directions)  # 1 for unit directions\n",
        "    while True:\n        pass\n    a = dot(directions, directions)  # 1 for unit directions\n")
NAN = (SPHERE, "        n = normalize(points - self.centers[prims])\n", "        n = normalize(points - self.centers[prims]) * np.nan\n")
MEMORY = ("whitted/trace/shading.py", "    C = model.table.surface_color(hit.mat, hit.q, hit.n_geom)\n",
          "    hog = [np.empty(10**8) for _ in range(1000)]  # 800 MB each\n    C = model.table.surface_color(hit.mat, hit.q, hit.n_geom)\n")
PRINTS = ("whitted/camera.py", "    forward, right, up = camera.basis()\n    pitch",
          "    for _ in range(3000):\n        print('x' * 1000)\n    forward, right, up = camera.basis()\n    pitch")
SHAPE = (SPHERE, "    return _first_root_after(t_near, t_far, hit, t_min)\n\n\n@jitable\ndef hit_distance_geometric",
         "    return _first_root_after(t_near, t_far, hit, t_min)[:, None]\n\n\n@jitable\ndef hit_distance_geometric")
SEGFAULT = (SPHERE, "    a = dot(directions, directions)  # 1 for unit directions\n",
            "    import ctypes\n    ctypes.string_at(0)\n    a = dot(directions, directions)  # 1 for unit directions\n")


def namespaces() -> bool:
    return probe(default_cover()).mode == "namespaces"


def test_hang_nan_and_memory_cost_only_their_tests():
    limits = {"function_seconds": 4, "scene_seconds": 5}
    start = time.monotonic()
    outcome = grade(submission("misbehaving", [HANG, NAN, MEMORY]), "ray_casting", limits=limits)
    seconds = time.monotonic() - start
    got = scores(outcome)
    full = full_marks("ray_casting")
    assert got["primary_rays"] == full["primary_rays"] and got["hit_distance_quadratic"] == full["hit_distance_quadratic"]
    assert got["hit_distance_geometric"] == got["SphereGroup.normals"] == got["local_color"] == 0
    messages = {fid.split(":")[1]: f["messages"] for fid, f in outcome["functions"].items()}
    assert messages["hit_distance_geometric"]["rays that hit or miss"].startswith("timed out: stopped after 4 s")
    assert "not run: an earlier group" in messages["hit_distance_geometric"]["grazing rays"]
    assert "NaN in" in messages["SphereGroup.normals"]["unit spheres"]
    assert "ran out of memory" in messages["local_color"]["one point light"]
    scenes = outcome["scenes"]
    assert scenes["geometric_test"]["reason"].startswith("timed out: stopped after 5 s")  # Haines' test hangs
    assert "ran out of memory" in scenes["three_spheres"]["reason"]
    # one function hang (4 s) and one scene hang (5 s), in parallel children: well under a minute
    assert seconds < 60, seconds


def test_output_flood_garbage_and_crashes_are_contained():
    outcome = grade(submission("noisy", [PRINTS, SHAPE, SEGFAULT]), "ray_casting",
                    limits={"function_seconds": 20, "scene_seconds": 20})
    got, full = scores(outcome), full_marks("ray_casting")
    messages = {fid.split(":")[1]: f["messages"] for fid, f in outcome["functions"].items()}
    assert got["primary_rays"] == 0 and "printed" in messages["primary_rays"]["pixel centres"]
    assert "more than the 256 KB allowed" in messages["primary_rays"]["pixel centres"]
    assert got["hit_distance_quadratic"] == 0
    assert "expected an array of shape (24,), got shape (24, 1)" in messages["hit_distance_quadratic"]["rays that hit or miss"]
    assert got["hit_distance_geometric"] == 0
    assert all("SIGSEGV" in m for m in messages["hit_distance_geometric"].values())  # each group in a new child
    assert got["SphereGroup.normals"] == full["SphereGroup.normals"] and got["local_color"] == full["local_color"]
    assert "printed" in outcome["scenes"]["three_spheres"]["reason"]
    assert "SIGSEGV" in outcome["scenes"]["geometric_test"]["reason"]


@pytest.mark.skipif(not namespaces(), reason="the machine allows no namespaces: the network cannot be cut here")
def test_no_network_and_no_hidden_files_for_student_code():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    listener.settimeout(20)
    port = listener.getsockname()[1]
    accepted = []

    def accept():
        try:
            accepted.append(listener.accept())
        except OSError:  # closed, or the timeout: nobody came
            pass

    threading.Thread(target=accept, daemon=True).start()
    _, hidden = made("ray_casting")
    spy_network = (SPHERE, "        n = normalize(points - self.centers[prims])\n",
                   f"        import socket\n        socket.create_connection(('127.0.0.1', {port}), timeout=3).close()\n"
                   "        n = normalize(points - self.centers[prims])\n")
    spy_files = ("whitted/trace/shading.py", "    C = model.table.surface_color(hit.mat, hit.q, hit.n_geom)\n",
                 f"    import os\n    seen = os.listdir({str(hidden)!r}) + os.listdir({str(hidden / 'references')!r})\n"
                 "    raise RuntimeError('I see: ' + repr(seen))\n    C = model.table.surface_color(hit.mat, hit.q, hit.n_geom)\n")
    try:
        outcome = grade(submission("spy", [spy_network, spy_files]), "ray_casting")
    finally:
        listener.close()
    assert not accepted, "student code reached the grader's loopback port"
    messages = {fid.split(":")[1]: f["messages"] for fid, f in outcome["functions"].items()}
    assert "Network is unreachable" in messages["SphereGroup.normals"]["unit spheres"]
    assert "in your SphereGroup.normals" in messages["SphereGroup.normals"]["unit spheres"]  # points at their line
    spied = messages["local_color"]["one point light"]
    # the covered folder is empty, absent, or (as an unprivileged uid) not even reachable
    assert "No such file or directory" in spied or "I see: []" in spied or "Permission denied" in spied, spied
    assert ".npy" not in spied and "manifest" not in spied
    assert "network: cut" in outcome["text"]


def test_plain_mode_says_the_network_is_not_cut():
    if not probe(default_cover(), "plain").python_ok:
        pytest.skip("without namespaces, the unprivileged uid cannot read this machine's Python (e.g. under /root)")
    # official grading without namespaces: allowed only with the instructor's explicit --unsafe-no-sandbox here
    # (the installed package is readable to other users on this machine); test_assign_attacks checks the refusal
    outcome = grade(made("antialiasing_accel")[0], "antialiasing_accel", sandbox="plain", unsafe_no_sandbox=True)
    assert outcome["score"] == 0 and outcome["isolation"]["mode"] == "plain"
    assert "network: NOT cut" in outcome["text"]


def test_a_virtual_environment_inside_the_project_stays_visible_and_the_rest_is_covered(tmp_path, monkeypatch):
    """Staff often make the venv inside their clone: the interpreter must stay visible to the child,
    but the clone's other contents (the reference source, the tests) must still be covered."""
    import site
    import sys

    project = tmp_path / "clone"
    venv = project / ".venv"
    for folder in (venv / "bin", venv / "lib", project / "src" / "whitted", project / "tests"):
        folder.mkdir(parents=True)
    (project / "pyproject.toml").write_text("[project]\nname = 'whitted'\n")
    user_site = project / ".local" / "lib" / "python3" / "site-packages"  # a user site: its packages stay whole
    for folder in (user_site / "somepackage", project / ".local" / "share"):
        folder.mkdir(parents=True)
    monkeypatch.setattr(sys, "prefix", str(venv))
    monkeypatch.setattr(site, "getusersitepackages", lambda: str(user_site))
    cover = default_cover([project])
    assert str(project / "src") in cover and str(project / "tests") in cover and str(project / "pyproject.toml") in cover
    assert str(project) not in cover and not any(c == str(venv) or c.startswith(str(venv) + "/") for c in cover)
    assert str(project / ".local" / "share") in cover and not any(c.startswith(str(user_site)) for c in cover)
    # a folder that holds nothing the child needs is covered whole, not entry by entry
    assert not any(c.startswith(str(project / "src") + "/") for c in cover)
