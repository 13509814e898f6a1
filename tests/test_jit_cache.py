"""numba's cache follows every kernel module: an edit of a callee's file starts a fresh cache."""

from __future__ import annotations

import os
import pathlib
import shutil

import pytest

from erik import _jit


def _copy_package(tmp_path: pathlib.Path) -> pathlib.Path:
    src = pathlib.Path(_jit.__file__).resolve().parent
    dst = tmp_path / "erik"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def test_the_digest_changes_with_any_kernel_module_and_only_with_them(tmp_path):
    pkg = _copy_package(tmp_path)
    before = _jit.kernel_digest(pkg)
    assert before == _jit.kernel_digest(pathlib.Path(_jit.__file__).resolve().parent)

    (pkg / "registry.py").write_text((pkg / "registry.py").read_text() + "\n# no kernel here\n")
    assert _jit.kernel_digest(pkg) == before  # not a kernel module

    callee = next(f for f in sorted(pkg.glob("_erik_*.py")) if "njit" in f.read_text())
    callee.write_text(callee.read_text() + "\n# an edit of a callee\n")
    after = _jit.kernel_digest(pkg)
    assert after != before

    classic = pkg / "classic" / "_steps.py"
    classic.write_text(classic.read_text() + "\n# and of a classic kernel\n")
    assert _jit.kernel_digest(pkg) not in (before, after)


@pytest.mark.skipif(not _jit.JIT_ENABLED, reason="numba is not installed")
def test_numba_caches_in_the_folder_of_this_kernel_version():
    import numba

    numba.core.config.reload_config()  # numba re-reads the environment before compiling
    if _jit.USER_CACHE_DIR is not None:
        assert numba.config.CACHE_DIR == _jit.USER_CACHE_DIR  # the user's choice wins
    else:
        assert pathlib.Path(numba.config.CACHE_DIR).name == f"numba-{_jit.kernel_digest()}"
        assert os.environ["NUMBA_CACHE_DIR"] == numba.config.CACHE_DIR  # inherited by workers


@pytest.mark.skipif(not _jit.JIT_ENABLED, reason="numba is not installed")
def test_numba_imported_before_erik_still_caches_in_the_folder_of_this_kernel_version():
    # a benchmark or a notebook that imports numba first: its configuration is already
    # read, so erik must make it re-read the folder before any erik kernel is decorated
    import subprocess
    import sys

    code = (
        "import numba, os\n"
        "import erik._jit as j\n"
        "print(numba.config.CACHE_DIR, os.path.join(j.__file__))\n"
        "import erik\n"
        "from erik._erik_pipeline import erik_solve\n"
        "print(erik_solve._cache._cache_path)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    first, second = out.stdout.splitlines()[:2]
    folder = f"numba-{_jit.kernel_digest()}"
    assert pathlib.Path(first.split()[0]).name == folder
    assert folder in second  # the kernel's cache index lives there, not next to its source


@pytest.mark.skipif(not _jit.JIT_ENABLED, reason="numba is not installed")
def test_a_second_process_loads_the_solve_entry_point_from_the_cache():
    # issue 12 item 5: Solver.solve calls the entry point of one explicit signature of
    # erik.solver_call.solve_call (erik.solver_call.make_call); a fresh process must load
    # it (and the bundle's constructor) from numba's cache, not compile it again
    import subprocess
    import sys

    import numpy as np

    import erik
    from erik.solver_call import _new_bundle, solve_call  # type: ignore[attr-defined]

    target, posture = np.array([0.6, 0.0, 0.8, 0.0]), np.array([0.1, -0.2, 0.3, 0.4, 0.0])
    here = erik.Solver(erik.preset("C")).solve(target, posture)  # compiles or loads: the cache is there
    assert solve_call.stats.cache_path == _new_bundle.stats.cache_path
    code = (
        "import numpy as np, erik\n"
        "from erik.solver_call import _new_bundle, solve_call\n"
        "t, p = np.array([0.6, 0.0, 0.8, 0.0]), np.array([0.1, -0.2, 0.3, 0.4, 0.0])\n"
        "r = erik.Solver(erik.preset('C')).solve(t, p)\n"
        "for f in (solve_call, _new_bundle):\n"
        "    print(sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()))\n"
        "print(r.error.hex(), *(a.hex() for a in r.angles))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": numba_cache_dir()}  # the folder this process used
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    lines = out.stdout.splitlines()
    for line in lines[:2]:
        hits, misses = (int(v) for v in line.split())
        assert hits >= 1 and misses == 0, out.stdout
    assert lines[2].split() == [here.error.hex(), *(a.hex() for a in here.angles)]  # the same bits


def numba_cache_dir() -> str:
    """The folder numba caches in for this process (``erik._jit`` sets it at import)."""
    import numba

    return str(numba.config.CACHE_DIR)


@pytest.mark.skipif(not _jit.JIT_ENABLED, reason="numba is not installed")
def test_kernels_compile_for_the_portable_cpu_unless_the_user_chose_one():
    """On an x86-64 host with AVX2 and FMA erik's kernels are compiled for x86-64-v3 (the
    same bits on every such host; numba's own default, the host CPU, made them 1.6 × slower
    on an AVX-512 Zen 5), numba imported first or not; a NUMBA_CPU_NAME the user set wins."""
    import subprocess
    import sys

    code = "import numba\nimport erik\nprint(numba.config.CPU_NAME, repr(numba.config.CPU_FEATURES))\n"
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    expected = _jit._portable_cpu()
    assert out.stdout.split() == ([expected, "''"] if expected else ["None", "None"])  # the level's own features
    import llvmlite.binding as llvm

    env["NUMBA_CPU_NAME"] = llvm.get_host_cpu_name()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == [llvm.get_host_cpu_name(), "None"]
    # numba imported and used before erik: its code generator is built already, so erik
    # leaves the CPU alone (a change now would only mislabel the cache)
    env.pop("NUMBA_CPU_NAME")
    first = "import numba\nnumba.njit(lambda x: x + 1)(1)\n" + code
    out = subprocess.run([sys.executable, "-c", first], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["None", "None"]
