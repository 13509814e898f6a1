"""erik.io.usd: skeleton / library round trips, rest offsets, compliance, golden file, bad files."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

pxr = pytest.importorskip("pxr")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt  # noqa: E402

import erik  # noqa: E402
from erik import rotations as Q  # noqa: E402
from erik.errors import FileFormatError  # noqa: E402
from erik.io import usd  # noqa: E402

GOLDEN = pathlib.Path(__file__).parent / "golden"


@pytest.mark.parametrize("name", erik.PRESET_NAMES)
def test_preset_round_trip_is_exact_and_compliant(tmp_path, name):
    sk = erik.preset(name)
    path = usd.write_skeleton(tmp_path / f"{name}.usda", sk)
    back = usd.read_skeleton(path)
    assert back == sk  # names, axes, segments and limits bit for bit, and the name
    assert usd.check_compliance(path) == []


def test_library_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    sk = erik.preset("F")
    postures = rng.uniform(-2.5, 2.5, size=(7, sk.n_joints))  # may exceed the limits
    names = [f"pose_{i}" for i in range(7)]
    path = usd.write_library(tmp_path / "lib.usdc", sk, names, postures)
    sk2, names2, postures2 = usd.read_library(path)
    assert sk2 == sk and names2 == names
    # UsdSkel stores rotations as float32 quaternions
    np.testing.assert_allclose(postures2, postures, atol=2e-6)
    assert usd.check_compliance(path) == []


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=5, max_size=5))
def test_any_posture_inside_the_limits_survives_a_round_trip(tmp_path_factory, angles):
    sk = erik.preset("D")  # ±π: the whole circle
    path = tmp_path_factory.mktemp("rt") / "p.usda"
    usd.write_library(path, sk, ["p"], np.array([angles]))
    _, _, back = usd.read_library(path)
    d = np.angle(np.exp(1j * (back[0] - np.array(angles))))  # equal modulo 2π
    assert np.abs(d).max() < 2e-6
    assert np.all(back[0] >= sk.lower - 1e-6) and np.all(back[0] <= sk.upper + 1e-6)


def test_golden_usda_for_a_tiny_skeleton(tmp_path):
    sk = erik.Skeleton(
        (
            erik.Joint("yaw", (0, 1, 0), (0, 0.5, 0), -1.0, 1.0),
            erik.Joint("pitch", (1, 0, 0), (0, 0.25, 0.0), -0.5, 1.5),
        ),
        name="tiny",
    )
    path = usd.write_library(tmp_path / "tiny.usda", sk, ["rest", "nod"], np.array([[0.0, 0.0], [0.25, 0.75]]))
    golden = GOLDEN / "tiny_library.usda"
    assert path.read_text() == golden.read_text(), (
        "writer output changed; regenerate tests/golden/tiny_library.usda if intended"
    )
    assert usd.check_compliance(golden) == []
    sk2, names, post = usd.read_library(golden)
    assert sk2 == sk and names == ["rest", "nod"]
    np.testing.assert_allclose(post, [[0.0, 0.0], [0.25, 0.75]], atol=1e-6)


def _rest_offset_rig(path, thetas):
    """A hand-built UsdSkel rig with rest rotations and axes in each joint's own frame."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdSkel.Root.Define(stage, "/Rig")
    stage.SetDefaultPrim(root.GetPrim())
    skel = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    rng = np.random.default_rng(0)
    n = 4
    rest_q = [Q.qnormalize(tuple(rng.normal(size=4))) for _ in range(n)]
    rest_t = [(0, 0, 0)] + [tuple(rng.normal(size=3)) for _ in range(n - 1)]
    axes = [tuple(v / np.linalg.norm(v)) for v in rng.normal(size=(n, 3))]
    tokens = ["a", "a/b", "a/b/c", "a/b/c/d"]
    skel.CreateJointsAttr(tokens)

    def mat(q, t):
        m = Gf.Matrix4d(1.0)
        m.SetTransform(Gf.Rotation(Gf.Quatd(q[0], Gf.Vec3d(*q[1:]))), Gf.Vec3d(*map(float, t)))
        return m

    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([mat(q, t) for q, t in zip(rest_q, rest_t, strict=False)]))
    world, bind = Gf.Matrix4d(1.0), []
    for q, t in zip(rest_q, rest_t, strict=False):
        world = mat(q, t) * world  # row vectors: local first, then parent
        bind.append(Gf.Matrix4d(world))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))
    prim = skel.GetPrim()
    prim.CreateAttribute("erik:axes", Sdf.ValueTypeNames.Double3Array, custom=True).Set(
        Vt.Vec3dArray([Gf.Vec3d(*a) for a in axes])
    )
    prim.CreateAttribute("erik:lowerLimits", Sdf.ValueTypeNames.DoubleArray, custom=True).Set([-3.0] * n)
    prim.CreateAttribute("erik:upperLimits", Sdf.ValueTypeNames.DoubleArray, custom=True).Set([3.0] * n)
    prim.CreateAttribute("erik:endSegment", Sdf.ValueTypeNames.Double3, custom=True).Set(Gf.Vec3d(0.1, 0.7, -0.2))
    anim = UsdSkel.Animation.Define(stage, "/Rig/Anim")
    anim.CreateJointsAttr(tokens)
    anim.CreateTranslationsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, t)) for t in rest_t]))
    anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * n))
    for f, th in enumerate(thetas):
        rots = [Q.qmul(rest_q[k], Q.qaa(axes[k], th[k])) for k in range(n)]
        anim.CreateRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(r[0], Gf.Vec3f(*r[1:])) for r in rots]), f + 1)
    UsdSkel.BindingAPI.Apply(prim).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    stage.GetRootLayer().Save()
    return stage, skel


def test_rest_offsets_map_onto_the_model_as_erik_notes_7_says(tmp_path):
    """FK of the imported skeleton reproduces UsdSkel's own joint transforms at every frame."""
    rng = np.random.default_rng(1)
    thetas = rng.uniform(-2.0, 2.0, size=(3, 4))
    path = tmp_path / "rig.usda"
    stage, skel = _rest_offset_rig(path, thetas)
    anim = usd.read_joint_animation(path)
    np.testing.assert_allclose(anim.angles_rad, thetas, atol=2e-6)
    query = UsdSkel.Cache().GetSkelQuery(skel)
    rest = query.ComputeJointSkelTransforms(Usd.TimeCode(1), True)  # atRest: M_k and the rest origins
    for f in range(3):
        xforms = query.ComputeJointSkelTransforms(Usd.TimeCode(f + 1))
        pose = erik.forward_kinematics(anim.skeleton, anim.angles_rad[f])
        for k in range(4):
            t = xforms[k].ExtractTranslation()
            np.testing.assert_allclose(pose.positions[k], [t[0], t[1], t[2]], atol=1e-5)
            # world orientation of the real joint = Ω_k · M_k (docs/conventions.md §7)
            m_k = usd.quat_from_gf(rest[k].ExtractRotationQuat())
            want = Q.qmul(tuple(pose.orientations[k]), m_k)
            got = usd.quat_from_gf(xforms[k].ExtractRotationQuat())
            assert Q.qdist(want, got) < 1e-5
        tip = xforms[3].Transform(Gf.Vec3d(0.1, 0.7, -0.2))  # the Superpoint
        np.testing.assert_allclose(pose.positions[4], [tip[0], tip[1], tip[2]], atol=1e-5)


def _edit(path, fn):
    stage = Usd.Stage.Open(str(path))
    fn(stage)
    stage.GetRootLayer().Save()


def _library(tmp_path):
    sk = erik.preset("C")
    return usd.write_library(tmp_path / "lib.usda", sk, ["a", "b"], np.zeros((2, 5)))


def test_missing_attribute_names_file_prim_and_attribute(tmp_path):
    path = _library(tmp_path)
    _edit(path, lambda s: s.GetPrimAtPath("/C/Skeleton").RemoveProperty("erik:upperLimits"))
    with pytest.raises(FileFormatError) as e:
        usd.read_skeleton(path)
    msg = str(e.value)
    assert str(path) in msg and "/C/Skeleton" in msg and "erik:upperLimits" in msg and "missing" in msg


def test_wrong_array_length_names_the_attribute(tmp_path):
    path = _library(tmp_path)
    _edit(path, lambda s: s.GetPrimAtPath("/C/Skeleton").GetAttribute("erik:lowerLimits").Set([-1.0, -1.0, -1.0]))
    with pytest.raises(FileFormatError, match=r"erik:lowerLimits: has 3 entries, expected 5"):
        usd.read_library(path)


def test_rotation_not_about_the_axis_is_rejected_with_time_code(tmp_path):
    path = _library(tmp_path)

    def bad(s):
        attr = UsdSkel.Animation(s.GetPrimAtPath("/C/Animation")).GetRotationsAttr()
        rots = list(attr.Get(2))
        rots[1] = Gf.Quatf(math.cos(0.3), Gf.Vec3f(0.0, math.sin(0.3), 0.0))  # about Y; joint 1 turns about X
        attr.Set(Vt.QuatfArray(rots), 2)

    _edit(path, bad)
    with pytest.raises(FileFormatError, match=r"time code 2, joint 'j1_X': is not a rotation about"):
        usd.read_library(path)


def test_names_count_must_match_samples(tmp_path):
    path = _library(tmp_path)
    _edit(path, lambda s: s.GetPrimAtPath("/C/Animation").GetAttribute("erik:sampleNames").Set(["only_one"]))
    with pytest.raises(FileFormatError, match="erik:sampleNames: has 1 names but rotations has 2"):
        usd.read_library(path)


def test_not_a_chain_and_not_usd(tmp_path):
    path = _library(tmp_path)
    _edit(
        path, lambda s: s.GetPrimAtPath("/C/Skeleton").GetAttribute("joints").Set(["a", "b", "a/c", "a/c/d", "a/c/d/e"])
    )
    with pytest.raises(FileFormatError, match="one chain"):
        usd.read_skeleton(path)
    junk = tmp_path / "junk.usda"
    junk.write_text('#usda 1.0\ndef Xform "x" {\n  float a = \n')
    # issue 13 item 8: file:line:column and the parser's own message, no OpenUSD internals
    with pytest.raises(FileFormatError, match=r"junk\.usda:3:3: not a readable USD file: Expected \} at") as e:
        usd.read_skeleton(junk)
    assert "pxrInternal" not in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(FileFormatError, match="no such file"):
        usd.read_skeleton(tmp_path / "absent.usda")


def test_failed_write_leaves_nothing(tmp_path):
    sk = erik.preset("A")
    with pytest.raises(erik.ErikError):
        usd.write_library(tmp_path / "x.usda", sk, ["a", "a"], np.zeros((2, 3)))
    with pytest.raises(erik.ErikError):
        usd.write_library(tmp_path / "y.usda", sk, ["a"], np.full((1, 3), np.nan))
    with pytest.raises(erik.ErikError, match="must end in"):
        usd.write_skeleton(tmp_path / "z.txt", sk)
    assert list(tmp_path.iterdir()) == []


def test_results_are_written_back_onto_the_input_rig(tmp_path):
    """A rig with rest rotations keeps its joints, rest transforms and axes on write-back."""
    rng = np.random.default_rng(2)
    thetas = rng.uniform(-2.0, 2.0, size=(2, 4))
    src = tmp_path / "rig.usda"
    _rest_offset_rig(src, thetas)
    anim = usd.read_joint_animation(src)
    new = rng.uniform(-2.0, 2.0, size=(3, 4))
    out = usd.write_joint_animation(tmp_path / "out.usda", anim.skeleton, new, rig=anim.rig)
    assert usd.check_compliance(out) == []
    back = usd.read_joint_animation(out)
    assert back.skeleton.isclose(anim.skeleton, atol=1e-12)
    np.testing.assert_allclose(back.angles_rad, new, atol=2e-6)
    stage_in = Usd.Stage.Open(str(src))
    s_in = UsdSkel.Skeleton(stage_in.GetPrimAtPath("/Rig/Skel"))
    stage_out = Usd.Stage.Open(str(out))
    s_out = next(UsdSkel.Skeleton(p) for p in stage_out.Traverse() if p.IsA(UsdSkel.Skeleton))
    assert list(s_out.GetJointsAttr().Get()) == list(s_in.GetJointsAttr().Get())
    for a, b in zip(s_out.GetRestTransformsAttr().Get(), s_in.GetRestTransformsAttr().Get(), strict=False):
        np.testing.assert_allclose(np.array(a), np.array(b), atol=1e-12)
    # the posed joints, as UsdSkel computes them, are our forward kinematics
    query = UsdSkel.Cache().GetSkelQuery(s_out)
    for f in range(3):
        xf = query.ComputeJointSkelTransforms(Usd.TimeCode(f + 1))
        pose = erik.forward_kinematics(back.skeleton, new[f])
        for k in range(4):
            t = xf[k].ExtractTranslation()
            np.testing.assert_allclose(pose.positions[k], [t[0], t[1], t[2]], atol=1e-5)
    # a different skeleton cannot be written onto this rig
    with pytest.raises(erik.ErikError, match="does not match"):
        usd.write_joint_animation(tmp_path / "bad.usda", erik.preset("B"), np.zeros((1, 4)), rig=anim.rig)
    assert not (tmp_path / "bad.usda").exists()


def test_zero_quaternion_in_a_library_is_refused(tmp_path, repo):
    import shutil

    from pxr import Gf, Usd, UsdSkel

    from erik.errors import FileFormatError

    lib = tmp_path / "lib.usda"
    shutil.copy(repo / "assets/libraries/lamp6_expressive.usda", lib)
    stage = Usd.Stage.Open(str(lib))
    anim = next(UsdSkel.Animation(p) for p in stage.Traverse() if p.IsA(UsdSkel.Animation))
    attr = anim.GetRotationsAttr()
    tc = attr.GetTimeSamples()[1]
    rots = list(attr.Get(tc))
    rots[2] = Gf.Quatf(0.0, 0.0, 0.0, 0.0)
    attr.Set(rots, tc)
    stage.GetRootLayer().Save()
    with pytest.raises(FileFormatError, match=r"time code .*joint .*not a unit quaternion \(\|q\| = 0\)"):
        usd.read_joint_animation(lib)


def test_rig_maths_local_rotations_and_joint_angles_invert_each_other():
    """docs/conventions.md §7: R_k · QAA(a_k, θ) written, θ read back; identity rests give RA_k = a_k."""
    from erik.io.usd import rig as R

    rng = np.random.default_rng(3)
    n = 4
    rest = rng.normal(size=(n, 4))
    rest /= np.linalg.norm(rest, axis=1)[:, None]
    axes = rng.normal(size=(n, 3))
    trans = rng.normal(size=(n, 3))
    end = rng.normal(size=3)
    model_axes, model_segs = R.model_axes_segments(rest, trans, axes, end)
    sk = erik.Skeleton(tuple(erik.Joint(f"j{k}", model_axes[k], model_segs[k]) for k in range(n)), name="r")
    local = axes / np.linalg.norm(axes, axis=1)[:, None]
    rig = R.UsdRig(sk, "/r", tuple("abcd"), rest, trans, local, end)
    thetas = rng.uniform(-3.0, 3.0, size=(5, n))
    rots = R.local_rotations(rig, thetas)
    assert rots.shape == (5, n, 4)
    for f in range(5):
        for k in range(n):
            theta, off = R.joint_angle(rig, k, tuple(rots[f, k]))
            assert off < 1e-12 and abs(theta - thetas[f, k]) < 1e-12
    ident = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    a2, s2 = R.model_axes_segments(ident, trans, axes, end)
    np.testing.assert_allclose(a2, local, atol=1e-15)
    np.testing.assert_allclose(s2[:-1], trans[1:], atol=1e-15)
    np.testing.assert_allclose(s2[-1], end, atol=1e-15)
    assert R.angle_near(-3.0, 3.0) == pytest.approx(2 * math.pi - 3.0)


def test_usd_suffixes_come_from_formats():
    from erik.io import formats

    assert usd.USD_SUFFIXES == formats.USD_WRITE_SUFFIXES
