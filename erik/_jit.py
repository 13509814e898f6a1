"""One switch between numba-compiled kernels and the same code as plain Python.

The hot path (quaternion algebra, forward kinematics, the error function and every
solver phase) is written once as functions over float64 arrays and tuples. When numba
is importable they are compiled in ``nopython`` mode with ``cache=True``; when it is
not (Blender's bundled Python, a robot's small computer) or when
``NUMBA_DISABLE_JIT=1`` is set, the very same functions run as ordinary Python.

Numba's on-disk cache checks only the source file of the function it compiled, not the
files of the kernels that function calls: after an edit of ``erik/_erik_refine.py`` a
cached ``erik_solve`` of ``erik/_erik_pipeline.py`` would keep running the old code. So,
unless ``NUMBA_CACHE_DIR`` is set, erik sets it (for this process and its children) to a
folder named by a digest of every kernel module (``__pycache__/numba-<digest>`` next to
this file, or the user's cache folder when the package folder is read-only): any kernel
edit starts a fresh cache.

numba compiles for the host CPU by default; unless ``NUMBA_CPU_NAME`` or
``NUMBA_CPU_FEATURES`` is set, erik has it compile for ``PORTABLE_CPU`` (x86-64-v3, its own
features) on an x86-64 host that has that level, for speed on AVX-512 hosts and the same
results on every such host (``PORTABLE_CPU`` below).
"""

from __future__ import annotations

import hashlib
import importlib
import os
import pathlib
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar, overload

_PACKAGE = pathlib.Path(__file__).resolve().parent


def kernel_digest(package: pathlib.Path = _PACKAGE) -> str:
    """16 hex digits over the path and bytes of every module of ``package`` that compiles kernels.

    A module counts when its source mentions ``njit``; ``package`` and ``package/classic``
    are searched (where erik's kernels live).
    """
    h = hashlib.sha256()
    for f in sorted([*package.glob("*.py"), *package.glob("classic/*.py")]):
        data = f.read_bytes()
        if b"njit" in data:
            h.update(f.relative_to(package).as_posix().encode() + b"\0" + data)
    return h.hexdigest()[:16]


def _cache_dir(digest: str) -> str | None:
    """A writable folder for numba's cache of this kernel version, or None."""
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for base in (_PACKAGE / "__pycache__", pathlib.Path(xdg) / "erik"):
        folder = base / f"numba-{digest}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK | os.X_OK):
            return str(folder)
    return None


#: The cache folder the user chose (``NUMBA_CACHE_DIR`` set before erik was imported), or None.
USER_CACHE_DIR: str | None = os.environ.get("NUMBA_CACHE_DIR") or None

# Through the environment, before numba is imported: numba re-reads its configuration
# from the environment before compiling, so a value set only on numba.config is lost.
# Worker processes (erik evaluate) inherit it.
if USER_CACHE_DIR is None and os.environ.get("NUMBA_DISABLE_JIT", "0") != "1":
    _folder = _cache_dir(kernel_digest())
    if _folder is not None:  # else numba's own default (next to each source file)
        os.environ["NUMBA_CACHE_DIR"] = _folder
        # numba imported before erik (a benchmark, a notebook) read its configuration
        # already: make it read the folder now, before any erik kernel is decorated, or
        # the kernels would be cached next to their sources and a stale one could run.
        if "numba" in sys.modules:
            sys.modules["numba"].core.config.reload_config()

#: The x86-64 level erik's kernels are compiled for on a host that has it (unless
#: ``NUMBA_CPU_NAME`` or ``NUMBA_CPU_FEATURES`` is set): its own features (AVX2, FMA; no
#: AVX-512) and its generic tuning, through ``NUMBA_CPU_NAME=x86-64-v3`` and an empty
#: ``NUMBA_CPU_FEATURES`` (numba passes the host's features otherwise). numba compiles for
#: the host CPU by default; on an AMD Zen 5 (``znver5``, AVX-512) that made the default
#: solve's kernel ≈ 1.5–1.7 × slower (docs/erik-algorithm.md, "The CPU the kernels are
#: compiled for"), and results differed in the last bits from one CPU model to the next.
PORTABLE_CPU = "x86-64-v3"
_V3_FEATURES = (
    "sse4.2",
    "popcnt",
    "cx16",
    "sahf",
    "avx",
    "avx2",
    "bmi",
    "bmi2",
    "f16c",
    "fma",
    "lzcnt",
    "movbe",
    "xsave",
)


def _portable_cpu() -> str | None:
    """``PORTABLE_CPU`` when the host is x86-64 with all its features, else None (numba's
    own choice: the host)."""
    import platform

    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    try:
        import llvmlite.binding as llvm

        features = llvm.get_host_cpu_features()
    except Exception:  # pragma: no cover - no llvmlite (no numba either) or no host query
        return None
    return PORTABLE_CPU if all(features.get(f, False) for f in _V3_FEATURES) else None


def _numba_has_compiled() -> bool:
    """True when numba, imported before erik, has compiled something already: its code
    generator is then built for the CPU it chose, and changing the CPU now would only
    mislabel erik's kernels in the on-disk cache."""
    if "numba" not in sys.modules:
        return False
    registry = sys.modules["numba"].core.registry
    return "_toplevel_target_context" in vars(registry.cpu_target)


#: The CPU the user chose for numba (``NUMBA_CPU_NAME`` set before erik was imported), or None.
USER_CPU_NAME: str | None = os.environ.get("NUMBA_CPU_NAME") or None

# Like the cache folder, through the environment (worker processes inherit it); numba
# imported before erik re-reads it now, unless it compiled something already. It applies
# to every numba kernel of the process: set NUMBA_CPU_NAME (e.g. to the host's own name,
# ``llvmlite.binding.get_host_cpu_name()``) to choose otherwise.
if (
    USER_CPU_NAME is None
    and "NUMBA_CPU_FEATURES" not in os.environ
    and os.environ.get("NUMBA_DISABLE_JIT", "0") != "1"
    and not _numba_has_compiled()
):
    _cpu = _portable_cpu()
    if _cpu is not None:
        os.environ["NUMBA_CPU_NAME"] = _cpu
        os.environ["NUMBA_CPU_FEATURES"] = ""  # the level's own features, not the host's
        if "numba" in sys.modules:
            sys.modules["numba"].core.config.reload_config()

try:  # pragma: no cover - exercised by whichever environment runs the tests
    _numba: ModuleType | None = importlib.import_module("numba")
except ImportError:  # pragma: no cover
    _numba = None

#: True when kernels are compiled by numba (False: plain Python).
JIT_ENABLED: bool = _numba is not None and os.environ.get("NUMBA_DISABLE_JIT", "0") != "1"

#: Any function; ``njit`` hands back a callable with the same signature (for type checkers).
F = TypeVar("F", bound=Callable[..., Any])


@overload
def njit(func: F, **options: Any) -> F: ...


@overload
def njit(func: None = None, **options: Any) -> Callable[[F], F]: ...


def njit(func: F | None = None, **options: Any) -> F | Callable[[F], F]:
    """``numba.njit(cache=True)`` when numba is present, else the function itself.

    Used bare (``@njit``) or with numba options (``@njit(parallel=True)``). The compiled
    dispatcher is called like the function, so type checkers see the function's own
    signature.
    """
    if func is None:
        return lambda f: njit(f, **options)
    if _numba is None:
        return func
    options.setdefault("cache", True)
    compiled: F = _numba.njit(**options)(func)
    return compiled


#: ``numba.prange`` (a parallel ``range`` inside ``@njit(parallel=True)``), else ``range``.
prange: type[range] = range if _numba is None else _numba.prange


def set_num_threads(n: int) -> None:
    """Limit numba's worker threads (no-op without numba)."""
    if _numba is not None and JIT_ENABLED:
        _numba.set_num_threads(max(1, min(int(n), _numba.config.NUMBA_NUM_THREADS)))


def get_num_threads() -> int:
    """Number of threads a parallel kernel uses (1 without numba)."""
    if _numba is not None and JIT_ENABLED:
        return int(_numba.get_num_threads())
    return 1
