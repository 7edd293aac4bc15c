"""The harness's variant choice: libLLVM discovery, the printed variant, lazy imports."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from whitted.reference import variant

SRC = str(Path(__file__).resolve().parents[2] / "src")


def run_python(code: str, **env) -> subprocess.CompletedProcess:
    environment = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""), **env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environment,
                          timeout=300)


@pytest.mark.parametrize("name, version", [
    ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1", (19, 1)),
    ("/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1", (15,)),
    ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", (19,)),
    ("/usr/lib/llvm-17/lib/libLLVM.so", (17,)),
    ("/opt/homebrew/opt/llvm/lib/libLLVM.dylib", None),
    ("/usr/lib/libc.so.6", None),
])
def test_llvm_version_from_the_file_name(name, version):
    assert variant.llvm_version_of(name) == version


def test_found_libraries_are_new_enough():
    for version, path in variant.find_libllvm():
        assert version[0] >= variant.MIN_LLVM
        assert os.path.isfile(path)


def test_import_whitted_loads_no_mitsuba():
    code = ("import sys, whitted, whitted.reference, whitted.reference.commands, whitted.reference.compare, "
            "whitted.reference.export, whitted.scene.mitsuba_xml\n"
            "print('mitsuba' in sys.modules, 'drjit' in sys.modules)")
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]


def test_the_variant_is_printed_and_llvm_is_chosen_when_a_new_llvm_exists():
    out = run_python("from whitted.reference.variant import mitsuba, variant_info\n"
                     "mitsuba()\nprint(variant_info().variant)")
    assert out.returncode == 0, out.stderr
    assert "mitsuba variant:" in out.stderr
    chosen = out.stdout.strip()
    if variant.find_libllvm():  # CI installs libllvm19: the llvm variant must be exercised
        assert chosen in ("llvm_ad_rgb", "cuda_ad_rgb")
    else:
        assert chosen in ("scalar_rgb", "cuda_ad_rgb")


def test_an_old_llvm_named_by_the_user_is_not_used():
    old = [p for p in ("/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1", "/usr/lib/x86_64-linux-gnu/libLLVM-14.so.1")
           if os.path.isfile(p)]
    if not old:
        pytest.skip("no old libLLVM on this machine")
    out = run_python("from whitted.reference.variant import mitsuba, variant_info\n"
                     "import drjit as dr\nmitsuba()\nprint(variant_info().variant, dr.detail.llvm_version()[0])",
                     DRJIT_LIBLLVM_PATH=old[0])
    assert out.returncode == 0, out.stderr
    name, major = out.stdout.split()
    assert name == "scalar_rgb" or int(major) >= variant.MIN_LLVM
