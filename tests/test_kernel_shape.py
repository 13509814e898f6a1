"""The ERIK kernels stay readable: no kernel function takes more than six parameters.

Issue 12, item 6: the chain, the lookup tables, the hyperparameters and the frames travel
as named bundles (``Chain``, ``Lut``, ``KernelParams``, ``Scratch``, ``Frames`` in
``erik._erik_base``), not as long lists of positional arrays. Counted on the source with
the AST, so the check does not depend on numba.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
KERNELS = sorted((REPO / "erik").glob("_erik_*.py"))
MAX_PARAMS = 6

#: Functions allowed above ``MAX_PARAMS``, each with its reason. An entry that no longer
#: needs the allowance fails the test too, so the list cannot go stale.
EXCEPTIONS: dict[tuple[str, str], str] = {
    ("_erik_refine.py", "_solve3"): (
        "a 3 × 3 Cholesky solve on scalars: the six entries of the symmetric matrix and the "
        "right-hand side; inlined in the refinement's hot loop, no array bundle to pass"
    ),
}


def _count(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = node.args
    return len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)


def _functions(path: pathlib.Path) -> dict[str, int]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name: _count(n) for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}


def test_the_counter_counts_every_kind_of_parameter() -> None:
    src = "def f(a, /, b, c=1, *d, e, **g): pass\ndef h(): pass\n"
    tree = ast.parse(src)
    got = {n.name: _count(n) for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert got == {"f": 6, "h": 0}


def test_there_are_kernel_modules() -> None:
    names = {p.name for p in KERNELS}
    assert {"_erik_base.py", "_erik_ccd.py", "_erik_phases.py", "_erik_pipeline.py"} <= names


@pytest.mark.parametrize("path", KERNELS, ids=lambda p: p.name)
def test_no_kernel_function_over_six_parameters(path: pathlib.Path) -> None:
    too_many = {
        name: n for name, n in _functions(path).items() if n > MAX_PARAMS and (path.name, name) not in EXCEPTIONS
    }
    assert not too_many, (
        f"erik/{path.name}: {too_many} take more than {MAX_PARAMS} parameters; "
        "pass the bundles (Chain, Lut, KernelParams, Scratch, Frames of erik/_erik_base.py) instead"
    )


@pytest.mark.parametrize(("module", "function"), sorted(EXCEPTIONS))
def test_every_exception_is_still_needed(module: str, function: str) -> None:
    counts = _functions(REPO / "erik" / module)
    assert function in counts, f"erik/{module}: {function} is gone; drop it from EXCEPTIONS"
    assert counts[function] > MAX_PARAMS, f"erik/{module}: {function} fits now; drop it from EXCEPTIONS"
