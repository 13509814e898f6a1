"""UsdSkel files erik did not write, hand-written as .usda text: read_usd_source and its refusals.

Float32 noise, no SkelRoot, extra and branched joints, the chain chosen by --root/--tip,
the zero rule (bind vs rest), Z-up and metersPerUnit, the skeleton's world transform,
axes guessed from the animation, and every refusal with its one-line message. Rotations
are made with scipy (not erik); USD matrices act on row vectors (upper 3×3 = Rᵀ).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

pytest.importorskip("pxr")

from scipy.spatial.transform import Rotation  # noqa: E402

import erik  # noqa: E402
from erik.errors import FileFormatError  # noqa: E402
from erik.io import usd  # noqa: E402
from erik.rig_model import Rig  # noqa: E402


def _mat(rotvec=(0.0, 0.0, 0.0), t=(0.0, 0.0, 0.0), *, scale=1.0, last=1.0) -> str:
    r = Rotation.from_rotvec(rotvec).as_matrix().T * scale  # row vectors
    rows = [(*r[i], 0.0) for i in range(3)] + [(*t, last)]
    return "(" + ", ".join("(" + ", ".join(f"{v:.9g}" for v in row) + ")" for row in rows) + ")"


def _quat(rotvec) -> str:
    x, y, z, w = Rotation.from_rotvec(rotvec).as_quat()
    return f"({w:.9g}, {x:.9g}, {y:.9g}, {z:.9g})"


def _file(
    tmp_path,
    joints,
    rest=None,
    bind=None,
    anim=None,
    *,
    up="Y",
    mpu=1.0,
    xform="",
    extra="",
    skelroot=False,
    name="f.usda",
):
    """A hand-written UsdSkel file: ``rest`` / ``bind`` lists of matrix strings, ``anim`` {time: [quat str]}."""
    lines = []
    if rest is not None:
        lines.append(f"uniform matrix4d[] restTransforms = [{', '.join(rest)}]")
    if bind is not None:
        lines.append(f"uniform matrix4d[] bindTransforms = [{', '.join(bind)}]")
    body = "\n            ".join(lines)
    tokens = ", ".join(f'"{j}"' for j in joints)
    anim_txt = rel = ""
    if anim is not None:
        samples = ",\n                ".join(f"{tc}: [{', '.join(q)}]" for tc, q in anim.items())
        anim_txt = f"""
            def SkelAnimation "Act"
            {{
                uniform token[] joints = [{tokens}]
                quatf[] rotations.timeSamples = {{
                {samples}
                }}
            }}"""
        rel = "rel skel:animationSource = </World/Obj/Skel/Act>"
    kind = "SkelRoot" if skelroot else "Xform"
    text = f"""#usda 1.0
(
    metersPerUnit = {mpu}
    upAxis = "{up}"
    timeCodesPerSecond = 24
)

def Xform "World"
{{
    def {kind} "Obj"
    {{
        {xform}
        def Skeleton "Skel" (
            prepend apiSchemas = ["SkelBindingAPI"]
        )
        {{
            uniform token[] joints = [{tokens}]
            {body}
            {extra}
            {rel}{anim_txt}
        }}
    }}
}}
"""
    p = tmp_path / name
    p.write_text(text)
    return p


def _arm(tmp_path, **kw):
    """A 3-joint chain with rest rotations about skewed axes and keyed turns about bone-local X, Z, X."""
    rests = [(0.2, -0.4, 0.1), (0.0, 0.3, -0.5), (0.6, 0.1, 0.2)]
    trans = [(0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.8, 0.0)]
    axes = [(1.0, 0, 0), (0, 0, 1.0), (1.0, 0, 0)]
    keys = {1: [0.3, -0.2, 0.5], 2: [-0.7, 0.4, 0.1], 3: [0.2, 0.9, -0.6]}
    anim = {}
    for tc, th in keys.items():
        anim[tc] = [
            _quat((Rotation.from_rotvec(r) * Rotation.from_rotvec(np.array(a) * t)).as_rotvec())
            for r, a, t in zip(rests, axes, th, strict=True)
        ]
    rest = [_mat(r, t) for r, t in zip(rests, trans, strict=True)]
    return _file(tmp_path, ["a", "a/b", "a/b/c"], rest=rest, anim=anim, **kw), keys, rests, axes


def _complete(src, end=(0.0, 0.5, 0.0)):
    import dataclasses

    lim = np.full(src.draft.n_joints, math.pi)
    return dataclasses.replace(src.draft, lower=-lim, upper=lim, end_segment=np.array(end)).complete()


# --------------------------------------------------------------------- reading foreign files


def test_no_skelroot_rest_rule_axes_guessed_and_angles_read_back(tmp_path):
    path, keys, rests, axes = _arm(tmp_path)
    src = usd.read_usd_source(path)
    d = src.draft
    assert d.names == ("a", "b", "c") and d.zero_rule == "rest" and d.symmetric_endpoint is None
    assert d.axis_sources == ("animation",) * 3
    np.testing.assert_allclose(d.local_axes, axes, atol=1e-6)
    for k, r in enumerate(rests):
        x, y, z, w = Rotation.from_rotvec(r).as_quat()
        assert abs(abs(np.dot(d.rest_rotations[k], [w, x, y, z])) - 1.0) < 1e-12
    assert d.missing() == [
        "joint 'a': no min / max",
        "joint 'b': no min / max",
        "joint 'c': no min / max",
        "no end segment",
    ]
    anim = src.read_animation(_complete(src))
    np.testing.assert_allclose(anim.angles_rad, np.array(list(keys.values())), atol=2e-6)


def test_float32_noise_is_accepted_and_renormalised(tmp_path):
    # Blender writes 0.99999994 for 1 and float32 rotation entries
    rest = [_mat((0.3, 0.2, -0.1), last=0.99999994), _mat((0.0, 0.4, 0.0), (0.0, 1.0000001, 0.0), scale=1.0000002)]
    path = _file(tmp_path, ["a", "a/b"], rest=rest, skelroot=True)
    d = usd.read_usd_source(path).draft
    np.testing.assert_allclose(np.linalg.norm(d.rest_rotations, axis=1), 1.0, atol=1e-15)
    x, y, z, w = Rotation.from_rotvec((0.0, 0.4, 0.0)).as_quat()
    assert abs(abs(np.dot(d.rest_rotations[1], [w, x, y, z])) - 1.0) < 1e-12
    assert d.axis_sources == ("", "")  # no animation: nothing to guess from


@pytest.mark.parametrize(
    ("rest", "message"),
    [
        (
            [_mat(last=0.9999)],
            r"f\.usda: prim /World/Obj/Skel, attribute restTransforms\[0\]: has a projective part "
            r"\(last column off \[0, 0, 0, 1\] by 0\.0001, float32 tolerance 1e-06\); "
            r"erik needs rotation \+ translation$",
        ),
        (
            [_mat(scale=1.01)],
            r"restTransforms\[0\]: is not a rigid transform \(scale, shear or mirror: .*float32 tolerance 1e-06\); "
            r"erik needs rotation \+ translation — apply the scale in the DCC$",
        ),
    ],
)
def test_not_rigid_beyond_float32_is_refused(tmp_path, rest, message):
    path = _file(tmp_path, ["a"], rest=rest)
    with pytest.raises(FileFormatError, match=message):
        usd.read_usd_source(path)


def test_bind_rule_parent_relative_and_warned_when_rest_differs(tmp_path):
    b0, b1 = Rotation.from_rotvec((0.1, 0.2, 0.3)), Rotation.from_rotvec((-0.5, 0.1, 0.4))
    t1 = np.array([0.2, 1.0, -0.1])
    bind = [_mat(b0.as_rotvec()), _mat(b1.as_rotvec(), t1)]  # skeleton space
    rest = [_mat((0.4, 0.0, 0.0)), _mat((0.0, 0.0, 0.0), (0.0, 1.0, 0.0))]  # "the first frame's pose"
    path = _file(tmp_path, ["a", "a/b"], rest=rest, bind=bind)
    off_a = np.degrees((b0.inv() * Rotation.from_rotvec((0.4, 0.0, 0.0))).magnitude())
    off_b = np.degrees((b0.inv() * b1).magnitude())  # rest b is the identity
    assert off_b > off_a
    with pytest.warns(
        usd.UsdRestWarning, match=rf"restTransforms and bindTransforms disagree \(joint 'b' by {off_b:.3g}°\)"
    ):
        src = usd.read_usd_source(path)
    d = src.draft
    assert d.zero_rule == "bind" and len(src.notes) == 1 and "zero rule 'bind'" in src.notes[0]
    local = b0.inv() * b1  # parent-relative
    x, y, z, w = local.as_quat()
    assert abs(abs(np.dot(d.rest_rotations[1], [w, x, y, z])) - 1.0) < 1e-12
    np.testing.assert_allclose(d.rest_translations[1], b0.inv().apply(t1), atol=1e-9)


def test_a_lone_control_bone_is_not_the_chain_and_branches_need_root_tip(tmp_path):
    rest = [_mat(), _mat(t=(0, 1, 0)), _mat(t=(1, 0, 0))]
    one = _file(tmp_path, ["arm", "arm/fore", "ctl"], rest=rest, name="ctl.usda")
    src = usd.read_usd_source(one)
    assert src.draft.names == ("arm", "fore") and src.joint_names_all == ("arm", "fore", "ctl")
    rest4 = [_mat(), _mat(t=(0, 1, 0)), _mat(t=(0, 1, 0)), _mat(t=(1, 0, 0))]
    tree = _file(tmp_path, ["a", "a/b", "a/b/c", "a/d"], rest=rest4, name="tree.usda")
    with pytest.raises(
        FileFormatError,
        match=r"tree\.usda: prim /World/Obj/Skel: several chains in the skeleton \(a → c; a → d\); "
        r"choose with --root/--tip \(joint names\)$",
    ):
        usd.read_usd_source(tree)
    assert usd.read_usd_source(tree, tip="c").draft.names == ("a", "b", "c")
    assert usd.read_usd_source(tree, root="b").draft.names == ("b", "c")
    assert usd.read_usd_source(tree, root="a", tip="d").draft.names == ("a", "d")
    assert usd.read_usd_source(tree, tip="a/b/c").draft.names == ("a", "b", "c")  # a path works too
    with pytest.raises(FileFormatError, match=r"joint 'a' branches \(b, d\); choose the tip with --tip$"):
        usd.read_usd_source(tree, root="a")
    with pytest.raises(FileFormatError, match=r"joint 'd' \(--tip\) is not below 'b' \(--root\); choose a tip under"):
        usd.read_usd_source(tree, root="b", tip="d")
    with pytest.raises(FileFormatError, match=r"no joint named 'zz' for --tip \(joints: a, b, c, d\)$"):
        usd.read_usd_source(tree, tip="zz")


def test_chain_root_below_other_joints_folds_their_rest(tmp_path):
    """--root below a parent joint: the parent's rest is part of the root's rest in skeleton space."""
    pr = Rotation.from_rotvec((0.0, 0.0, 0.7))
    rests = [pr.as_rotvec(), (0.3, 0.0, 0.0), (0.0, 0.2, 0.0)]
    trans = [(0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
    th = {1: [0.4, -0.3], 2: [-0.2, 0.6]}
    anim = {
        tc: [_quat((0.0, 0.0, 0.9))]  # the parent joint is animated too: ignored, taken at rest
        + [
            _quat((Rotation.from_rotvec(rests[k + 1]) * Rotation.from_rotvec((v, 0, 0))).as_rotvec())
            for k, v in enumerate(a)
        ]
        for tc, a in th.items()
    }
    path = _file(
        tmp_path, ["p", "p/a", "p/a/b"], rest=[_mat(r, t) for r, t in zip(rests, trans, strict=True)], anim=anim
    )
    src = usd.read_usd_source(path, root="a")
    d = src.draft
    want = pr * Rotation.from_rotvec(rests[1])
    x, y, z, w = want.as_quat()
    assert abs(abs(np.dot(d.rest_rotations[0], [w, x, y, z])) - 1.0) < 1e-12
    np.testing.assert_allclose(d.rest_translations[0], pr.apply(trans[1]), atol=1e-12)
    rig = _complete(src)
    np.testing.assert_allclose(src.read_animation(rig).angles_rad, np.array(list(th.values())), atol=2e-6)
    out = usd.write_joint_animation(tmp_path / "out.usda", rig, np.array([[0.1, 0.2]]), source=src)
    np.testing.assert_allclose(usd.read_joint_animation(out).angles_rad, [[0.1, 0.2]], atol=2e-6)


def test_zup_meters_per_unit_and_the_skeleton_world_transform(tmp_path):
    xform = """double3 xformOp:translate = (1, 2, 3)
        float3 xformOp:rotateXYZ = (0, 0, 90)
        float3 xformOp:scale = (2, 2, 2)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]"""
    path = _file(tmp_path, ["a"], rest=[_mat()], up="Z", mpu=0.01, xform=xform)
    f = usd.read_usd_source(path).draft.frame
    assert f.up_axis == "Z" and f.meters_per_unit == 0.01 and f.scale == pytest.approx(2.0)
    np.testing.assert_allclose(f.translation, [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(f.point_to_world([1.0, 0.0, 0.0]), [1.0, 4.0, 3.0], atol=1e-6)  # +X ↦ +Y, ×2
    bad = xform.replace("(2, 2, 2)", "(1, 2, 1)")
    path = _file(tmp_path, ["a"], rest=[_mat()], xform=bad, name="ns.usda")
    with pytest.raises(
        FileFormatError,
        match=r"ns\.usda: prim /World/Obj/Skel, its world transform \(xformOps of the prim and its ancestors\): "
        r"has a non-uniform scale \[.*\]; erik needs a uniform scale — apply the scale to the armature in the DCC$",
    ):
        usd.read_usd_source(path)
    path = _file(tmp_path, ["a"], rest=[_mat()], xform=xform.replace("(2, 2, 2)", "(-1, 1, 1)"), name="mirror.usda")
    with pytest.raises(FileFormatError, match=r"mirrors \(negative scale\); erik needs a proper rotation"):
        usd.read_usd_source(path)


def test_a_joint_turning_about_two_axes_is_left_blank(tmp_path):
    anim = {1: [_quat((0.3, 0, 0)), _quat((0, 0, 0))], 2: [_quat((0, 0.4, 0)), _quat((0, 0, 0))]}
    path = _file(tmp_path, ["a", "a/b"], rest=[_mat(), _mat(t=(0, 1, 0))], anim=anim)
    d = usd.read_usd_source(path).draft
    assert d.axis_sources == ("", "") and np.isnan(d.local_axes).all()
    assert d.missing()[0] == "joint 'a': no axis / min / max"


def test_a_rotation_off_the_axis_is_refused_with_joint_time_and_degrees(tmp_path):
    import dataclasses

    path, _, _, _ = _arm(tmp_path)
    src = usd.read_usd_source(path)
    rig = dataclasses.replace(_complete(src), local_axes=np.array([[1.0, 0, 0], [0, 1.0, 0], [1.0, 0, 0]]))
    with pytest.raises(
        FileFormatError,
        match=r"f\.usda: prim /World/Obj/Skel/Act, attribute rotations, time code 1, joint 'b': is not a rotation "
        r"about the joint's axis \[0\.0, 1\.0, 0\.0\] \(off by 11\.5°, tolerance 0\.01°\); fix the axis in the rig "
        r"file or key the joint about one axis$",
    ):
        src.read_animation(rig)


def test_other_refusals_name_the_cause_and_the_fix(tmp_path):
    path = _file(tmp_path, ["a/b"], rest=[_mat()], name="orphan.usda")
    with pytest.raises(
        FileFormatError,
        match=r"joints\[0\]: 'a/b': its parent joint 'a' is not in joints \(list every joint of the path\)$",
    ):
        usd.read_usd_source(path)
    path = _file(tmp_path, ["a"], rest=[_mat()], extra='custom token erik:zeroRule = "pose"', name="zr.usda")
    with pytest.raises(FileFormatError, match=r"attribute erik:zeroRule: must be 'rest' or 'bind', got 'pose'$"):
        usd.read_usd_source(path)
    path = _file(tmp_path, ["a"], name="none.usda")
    with pytest.raises(FileFormatError, match=r"attribute restTransforms: missing \(see docs/usd\.md"):
        usd.read_usd_source(path)
    two = tmp_path / "two.usda"
    two.write_text('#usda 1.0\ndef Skeleton "A" {\n}\ndef Skeleton "B" {\n}\n')
    with pytest.raises(FileFormatError, match=r"two\.usda: several skeletons \(/A, /B\); choose one with prim_path$"):
        usd.read_usd_source(two)
    src = usd.read_usd_source(_arm(tmp_path, name="arm.usda")[0])
    with pytest.raises(FileFormatError, match=r"the rig's joints \['x'\] are not the file's chain$"):
        src.read_animation(Rig.canonical(erik.Skeleton((erik.Joint("x", (1, 0, 0), (0, 1, 0)),))))


# ------------------------------------------------------------------------ erik's own files


def test_erik_files_read_as_before_same_angles_same_zero(repo):
    lib = repo / "assets/libraries/lamp6_expressive.usda"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # erik's own files warn about nothing
        src = usd.read_usd_source(lib)
    d = src.draft
    assert d.zero_rule == "rest" and d.symmetric_endpoint is True and d.missing() == []
    assert set(d.axis_sources) == {"erik:axes"}
    old = usd.read_joint_animation(lib)
    rig = d.complete()
    assert rig.skeleton == old.skeleton
    new = src.read_animation(rig)
    assert np.array_equal(new.angles_rad, old.angles_rad) and new.names == old.names
    assert src.erik_form and new.rig.source is None  # written back in erik's form, as before
    assert new.rig.joint_tokens == old.rig.joint_tokens and np.array_equal(new.rig.rest_rot, old.rig.rest_rot)


def test_erik_file_keeps_the_rest_zero_when_bind_is_edited(tmp_path):
    """Issue 13 item 6: an erik file's zero never moves with the bind pose."""
    from pxr import Gf, Usd, UsdSkel

    path = usd.write_library(tmp_path / "lib.usda", erik.preset("C"), ["a"], np.full((1, 5), 0.2))
    stage = Usd.Stage.Open(str(path))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/C/Skeleton"))
    binds = list(skel.GetBindTransformsAttr().Get())
    binds[0] = Gf.Matrix4d(1.0).SetRotate(Gf.Rotation(Gf.Vec3d(1, 0, 0), 30.0))
    skel.GetBindTransformsAttr().Set(binds)
    stage.GetRootLayer().Save()
    with pytest.warns(usd.UsdRestWarning, match=r"\(joint 'j0_Y' by 30°\); angle zero is the rest pose"):
        src = usd.read_usd_source(path)
    assert src.draft.zero_rule == "rest" and "bindTransforms ignored" in src.notes[0]
    np.testing.assert_allclose(src.read_animation(src.draft.complete()).angles_rad, 0.2, atol=1e-7)


def test_symmetric_endpoint_declared_written_and_read(tmp_path):
    rig = Rig.canonical(erik.preset("A"), symmetric_endpoint=False)
    out = usd.write_joint_animation(tmp_path / "a.usda", rig, np.zeros((1, 3)))
    assert usd.read_usd_source(out).draft.symmetric_endpoint is False
    plain = usd.write_joint_animation(tmp_path / "b.usda", erik.preset("A"), np.zeros((1, 3)))
    assert "symmetricEndpoint" not in plain.read_text()  # without a declaration: today's output


# ------------------------------------------------------------------ writing onto the user's rig


def test_write_onto_a_file_without_animation_keeps_everything(tmp_path):
    from pxr import Usd, UsdGeom, UsdSkel

    xform = """double3 xformOp:translate = (1, 2, 3)
        uniform token[] xformOpOrder = ["xformOp:translate"]"""
    rest = [_mat((0.1, 0.2, 0.3)), _mat((0.0, 0.5, 0.0), (0, 1, 0)), _mat((0.4, 0, 0), (1, 0, 0))]
    path = _file(tmp_path, ["a", "a/b", "ctl"], rest=rest, up="Z", mpu=0.01, xform=xform)
    src = usd.read_usd_source(path)
    import dataclasses

    rig = _complete(dataclasses.replace(src, draft=dataclasses.replace(src.draft, local_axes=np.eye(3)[:2])))
    out = usd.write_joint_animation(tmp_path / "o.usda", np.array([[0.3, -0.4]]), rig, source=src)  # agreed order
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == "Z" and UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/World/Obj/Skel"))
    assert list(skel.GetJointsAttr().Get()) == ["a", "a/b", "ctl"]
    src_stage = Usd.Stage.Open(str(path))
    want = UsdSkel.Skeleton(src_stage.GetPrimAtPath("/World/Obj/Skel")).GetRestTransformsAttr().Get()
    assert list(skel.GetRestTransformsAttr().Get()) == list(want)
    m = UsdGeom.Xformable(skel.GetPrim()).ComputeLocalToWorldTransform(Usd.TimeCode(1))
    assert tuple(m.ExtractTranslation()) == (1, 2, 3)
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/World/Obj/Skel/erikAnimation"))
    q = anim.GetRotationsAttr().Get(1)[2]
    x, y, z, w = Rotation.from_rotvec((0.4, 0, 0)).as_quat()
    assert abs(abs(np.dot([q.GetReal(), *q.GetImaginary()], [w, x, y, z])) - 1.0) < 1e-6  # ctl at its rest
    back = usd.read_joint_animation(out)
    np.testing.assert_allclose(back.angles_rad, [[0.3, -0.4]], atol=2e-6)
    other = Rig.canonical(erik.Skeleton((erik.Joint("x", (1, 0, 0), (0, 1, 0)),)))
    with pytest.raises(erik.ErikError, match=r"the rig's joints \['x'\] are not the file's chain \['a', 'b'\]$"):
        usd.write_joint_animation(tmp_path / "bad.usda", other, np.zeros((1, 1)), source=src)


# ----------------------------------------------------------------------- frames of target tracks


def test_zup_track_with_a_zup_skeleton_equals_the_csv(tmp_path):
    """docs/usd.md "Frames": a track is turned onto the skeleton's up axis, nothing else."""
    from erik.io.targets import read_targets

    qs = Rotation.from_rotvec([(0.3, 0.0, 0.0), (0.0, 0.5, 0.2)]).as_quat()[:, [3, 0, 1, 2]]  # (w, x, y, z)
    track = tmp_path / "track.usda"
    samples = ", ".join(f"{i + 1}: ({q[0]:.12g}, {q[1]:.12g}, {q[2]:.12g}, {q[3]:.12g})" for i, q in enumerate(qs))
    track.write_text(
        f"""#usda 1.0
(
    upAxis = "Z"
    timeCodesPerSecond = 24
)
def Xform "T"
{{
    quatd xformOp:orient.timeSamples = {{ {samples} }}
    uniform token[] xformOpOrder = ["xformOp:orient"]
}}
"""
    )
    csv = tmp_path / "t.csv"
    csv.write_text("w,x,y,z\n" + "\n".join(",".join(f"{v:.12g}" for v in q) for q in qs) + "\n")
    skel = usd.read_usd_source(_file(tmp_path, ["a"], rest=[_mat()], up="Z", name="zup.usda"))
    as_zup = usd.read_targets_usd(track, up_axis=skel.draft.frame.up_axis)
    np.testing.assert_allclose(as_zup.wxyz, read_targets(csv).wxyz, atol=1e-12)
    as_yup = usd.read_targets_usd(track)  # default: erik's Y-up skeletons, as before
    turn = Rotation.from_quat(as_yup.wxyz[0][[1, 2, 3, 0]]) * Rotation.from_quat(qs[0][[1, 2, 3, 0]]).inv()
    assert np.degrees(turn.magnitude()) == pytest.approx(90.0)
    with pytest.raises(erik.ErikError, match=r"up_axis must be 'Y', 'Z' or None, got 'X'$"):
        usd.read_targets_usd(track, up_axis="X")


def test_maya_houdini_style_skelroot_joint_names_and_agreeing_rest_and_bind(tmp_path):
    """A SkelRoot, jointNames that differ from the paths, rest = parent-relative bind: no warning."""
    r0, r1 = Rotation.from_rotvec((0.0, 0.0, 0.4)), Rotation.from_rotvec((0.3, 0.0, 0.0))
    t1 = np.array([0.0, 2.0, 0.0])
    rest = [_mat(r0.as_rotvec()), _mat(r1.as_rotvec(), t1)]
    bind = [_mat(r0.as_rotvec()), _mat((r0 * r1).as_rotvec(), r0.apply(t1))]  # composed into skeleton space
    names = 'uniform token[] jointNames = ["Hip", "Knee"]'
    path = _file(tmp_path, ["j0", "j0/j1"], rest=rest, bind=bind, extra=names, skelroot=True, mpu=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        src = usd.read_usd_source(path, tip="Knee")
    assert src.draft.names == ("Hip", "Knee") and src.draft.zero_rule == "bind" and src.notes == ()
    x, y, z, w = r1.as_quat()
    assert abs(abs(np.dot(src.draft.rest_rotations[1], [w, x, y, z])) - 1.0) < 1e-9
    assert src.draft.frame.meters_per_unit == 0.01


def test_parse_errors_are_trimmed_to_file_line_column_and_the_parsers_words(tmp_path):
    """Issue 13 item 8: no OpenUSD internals, the line:column kept."""
    deep = tmp_path / "deep.usda"
    deep.write_text('#usda 1.0\n\ndef Xform "a"\n{\n    double x = 1\n    double y = (\n}\n')
    with pytest.raises(
        FileFormatError, match=r"deep\.usda:7:1: not a readable USD file: parse error: unexpected '}' in </a.y>$"
    ) as e:
        usd.read_usd_source(deep)
    assert "pxrInternal" not in str(e.value) and ".cpp" not in str(e.value)
    binary = tmp_path / "bad.usdc"
    binary.write_bytes(b"PXR-USDC garbage")
    with pytest.raises(FileFormatError, match=r"bad\.usdc: not a readable USD file: File too small to contain"):
        usd.read_usd_source(binary)
    other = tmp_path / "hello.usda"
    other.write_text("hello")
    with pytest.raises(FileFormatError, match=r"hello\.usda: not a readable USD file: .*is not a valid usda layer$"):
        usd.read_usd_source(other)


def test_an_animated_skeleton_transform_is_noted_and_its_first_sample_taken(tmp_path):
    xform = """double3 xformOp:translate.timeSamples = { 1: (0, 0, 1), 5: (0, 0, 9) }
        uniform token[] xformOpOrder = ["xformOp:translate"]"""
    src = usd.read_usd_source(_file(tmp_path, ["a"], rest=[_mat()], xform=xform))
    np.testing.assert_allclose(src.draft.frame.translation, [0, 0, 1])
    assert src.notes == (
        f"{tmp_path / 'f.usda'}: the skeleton's world transform is animated (/World/Obj); "
        "its first time sample is the frame",
    )


def test_an_export_without_animation_is_refused_with_the_fix(tmp_path):
    import pathlib

    src = pathlib.Path(__file__).parent / "data" / "usd_foreign" / "blender_arm.usda"
    text = src.read_text(encoding="utf-8")
    f = tmp_path / "no_anim.usda"
    f.write_text("\n".join(ln for ln in text.splitlines() if "skel:animationSource" not in ln), encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = usd.read_usd_source(f, root="upper", tip="claw")
        n = src.draft.n_joints
        rig = Rig(
            src.draft.names,
            src.draft.rest_rotations,
            src.draft.rest_translations,
            np.tile([1.0, 0.0, 0.0], (n, 1)),
            np.full(n, -math.pi),
            np.full(n, math.pi),
            np.array([0.0, 0.1, 0.0]),
        )
        with pytest.raises(FileFormatError) as exc:
            src.read_animation(rig)
    msg = str(exc.value)
    assert "\n" not in msg and "no bound UsdSkel.Animation" in msg and "export with Animation ticked" in msg
