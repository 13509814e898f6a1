"""UsdSkel joints as DCCs write them: float32 transforms, joint trees and the chain in them.

docs/usd.md, "Files from Blender, Maya, Houdini". Blender, Maya and Houdini store their
transforms from float32 values (Blender writes 0.99999994 for 1), so a rest matrix is
accepted when it is rigid within ``RIGID_TOL`` and then renormalised. A Skeleton's
``joints`` are paths (``upper``, ``upper/fore``, …) that form a forest; erik's chain is one
path in it, chosen by ``--root`` / ``--tip`` joint names or, by default, the only chain
of more than one joint without a branch (``choose_chain``). Quaternions are (w, x, y, z).
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...errors import FileFormatError
from ...rotations import qnormalize, quat_from_matrix
from .stage import quat_from_gf

#: Tolerance on a rest / bind matrix's rigidity (|R Rᵀ − I|, det) and projective column:
#: float32 storage gives errors of a few 1e-8; the matrix is renormalised after the check.
RIGID_TOL = 1e-6


def rigid(p: pathlib.Path, m: Any, where: str) -> tuple[FloatArray, FloatArray]:
    """Rotation (w, x, y, z), shape (4,), and translation, shape (3,), of a rigid ``Gf.Matrix4d``.

    Accepted when rigid within ``RIGID_TOL`` (float32 storage); the rotation is
    renormalised (nearest rotation, then a unit quaternion).
    Raises:
        FileFormatError: naming ``where``, when the matrix has scale, shear, mirror or a
            projective part beyond the float32 tolerance.
    """
    full = np.array([[m[i][j] for j in range(4)] for i in range(4)], dtype=np.float64)
    if not np.all(np.isfinite(full)):
        raise FileFormatError(p, where, "matrix is not finite")
    r = full[:3, :3]
    err = float(np.max(np.abs(r @ r.T - np.eye(3))))
    if err > RIGID_TOL or np.linalg.det(r) < 0:
        raise FileFormatError(
            p,
            where,
            f"is not a rigid transform (scale, shear or mirror: |R·Rᵀ − I| = {err:.3g}, det = {np.linalg.det(r):.6g}, "
            f"float32 tolerance {RIGID_TOL:g}); erik needs rotation + translation — apply the scale in the DCC",
        )
    proj = float(np.max(np.abs(full[:, 3] - np.array([0.0, 0.0, 0.0, 1.0]))))
    if proj > RIGID_TOL:
        raise FileFormatError(
            p,
            where,
            f"has a projective part (last column off [0, 0, 0, 1] by {proj:.3g}, float32 tolerance {RIGID_TOL:g}); "
            "erik needs rotation + translation",
        )
    if err <= 1e-9 and proj <= 1e-9 and hasattr(m, "ExtractRotationQuat"):
        q = quat_from_gf(m.ExtractRotationQuat())  # double-precision files (erik's own) read exactly as before
    else:
        u, _, vt = np.linalg.svd(r)  # the nearest rotation: float32 noise removed
        # USD matrices act on row vectors: the column-vector rotation is the transpose
        qm = quat_from_matrix((u @ vt).T)
        q = (float(qm[0]), float(qm[1]), float(qm[2]), float(qm[3]))
    t = full[3, :3]
    return np.array(qnormalize(q)), np.array(t, dtype=np.float64)


def joint_parents(p: pathlib.Path, tokens: Sequence[str], where: str) -> list[int]:
    """Index of each joint's parent in ``tokens`` (−1 for a root); a missing parent path is refused."""
    index = {t: i for i, t in enumerate(tokens)}
    if len(index) != len(tokens):
        dup = sorted({t for t in tokens if list(tokens).count(t) > 1})
        raise FileFormatError(p, where, f"joint paths repeat: {dup}")
    parents = []
    for k, tok in enumerate(tokens):
        if "/" not in tok:
            parents.append(-1)
            continue
        up = tok.rsplit("/", 1)[0]
        if up not in index:
            raise FileFormatError(
                p, f"{where}[{k}]", f"{tok!r}: its parent joint {up!r} is not in joints (list every joint of the path)"
            )
        parents.append(index[up])
    return parents


def _name_index(names: Sequence[str], tokens: Sequence[str], name: str) -> int | None:
    for seq in (names, tokens, [t.rsplit("/", 1)[-1] for t in tokens]):
        hits = [i for i, s in enumerate(seq) if s == name]
        if len(hits) == 1:
            return hits[0]
    return None


def _path_up(parents: Sequence[int], k: int) -> list[int]:
    out = [k]
    while parents[out[-1]] >= 0:
        out.append(parents[out[-1]])
    return out[::-1]


def choose_chain(
    p: pathlib.Path,
    where: str,
    names: Sequence[str],
    tokens: Sequence[str],
    parents: Sequence[int],
    root: str | None = None,
    tip: str | None = None,
) -> list[int]:
    """Joint indices of erik's chain, root to tip, in a Skeleton's joint forest.

    Args:
        names: Joint names (``jointNames`` or the paths' last elements), length J.
        tokens: Joint paths, length J.
        parents: Parent index of each joint (−1 a root), length J.
        root: Name (or path) of the chain's first joint; default: from ``tip`` up to its
            tree's root, or the only candidate.
        tip: Name (or path) of the chain's last joint; default: from ``root`` down while
            there is one child.
    Returns:
        Indices into ``tokens``, root first, each the parent of the next.
    Raises:
        FileFormatError: an unknown name, a tip not below the root, a branch below a
            root with no tip, or (no names given) no or several candidate chains —
            naming the candidates and "choose with --root/--tip".
    """
    n_all = len(tokens)
    children: list[list[int]] = [[] for _ in range(n_all)]
    for k, pa in enumerate(parents):
        if pa >= 0:
            children[pa].append(k)

    def find(name: str, flag: str) -> int:
        k = _name_index(names, tokens, name)
        if k is None:
            known = ", ".join(names[:12]) + (" …" if n_all > 12 else "")
            raise FileFormatError(p, where, f"no joint named {name!r} for {flag} (joints: {known})")
        return k

    if root is None and tip is None:
        # a candidate: a root-to-leaf path with no branch on it, of more than one joint (a lone
        # control bone is not an arm); docs/usd.md, "Files from Blender, Maya, Houdini"
        leaves = [k for k in range(n_all) if not children[k]]
        paths = [_path_up(parents, k) for k in leaves]
        cands = [pa for pa in paths if len(pa) > 1 and all(len(children[j]) == 1 for j in pa[:-1])]
        if len(cands) == 1 and all(len(pa) == 1 or pa in cands for pa in paths):
            return cands[0]
        if len(paths) == 1:
            return paths[0]
        shown = "; ".join(f"{names[pa[0]]} → {names[pa[-1]]}" for pa in paths[:8])
        raise FileFormatError(
            p, where, f"several chains in the skeleton ({shown}); choose with --root/--tip (joint names)"
        )
    if tip is not None:
        t = find(tip, "--tip")
        up = _path_up(parents, t)
        if root is None:
            return up
        r = find(root, "--root")
        if r not in up:
            raise FileFormatError(
                p, where, f"joint {names[t]!r} (--tip) is not below {names[r]!r} (--root); choose a tip under the root"
            )
        return up[up.index(r) :]
    assert root is not None
    chain = [find(root, "--root")]
    while children[chain[-1]]:
        kids = children[chain[-1]]
        if len(kids) > 1:
            shown = ", ".join(names[c] for c in kids)
            raise FileFormatError(p, where, f"joint {names[chain[-1]]!r} branches ({shown}); choose the tip with --tip")
        chain.append(kids[0])
    return chain
