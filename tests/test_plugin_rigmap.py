"""The add-on's rig mapping (plugin/erik_blender/rigmap.py) without Blender.

The reference is Blender's own pose evaluation written out with 4×4 matrices
(``pose_k = pose_{k-1} · rest_{k-1}⁻¹ · rest_k · basis_k``), on chains with arbitrary
rest orientations (bends, rolls) and non-connected bones; docs/conventions.md §7 says the mapped
ERIK skeleton must reproduce it exactly.
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import erik
from erik import rotations as R

_PATH = pathlib.Path(__file__).resolve().parents[1] / "plugin" / "erik_blender" / "rigmap.py"
_spec = importlib.util.spec_from_file_location("erik_plugin_rigmap", _PATH)
rigmap = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = rigmap
_spec.loader.exec_module(rigmap)

AXES = ("X", "Y", "Z")
UNIT = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def random_quat(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def rot_matrix(q) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat4(q, t) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rot_matrix(q)
    m[:3, 3] = t
    return m


def random_chain(rng, n, connected=True):
    """BoneSpecs of a random chain: random rest orientations, lengths, gaps."""
    specs, heads = [], [rng.normal(size=3)]
    rests = [random_quat(rng) for _ in range(n)]
    lengths = rng.uniform(0.3, 2.0, n)
    for k in range(n):
        tail = heads[k] + rot_matrix(rests[k]) @ np.array([0.0, lengths[k], 0.0])
        heads.append(tail if connected else tail + rng.normal(scale=0.3, size=3))
    axes = [AXES[i] for i in rng.integers(0, 3, n)]
    for k in range(n):
        lo, hi = -rng.uniform(0.2, 3.0), rng.uniform(0.2, 3.0)
        specs.append(
            rigmap.BoneSpec(
                name=f"bone{k}",
                rest_matrix=mat4(rests[k], heads[k]),
                tail=heads[k] + rot_matrix(rests[k]) @ np.array([0.0, lengths[k], 0.0]),
                free_axes=(axes[k],),
                limits_rad=(lo, hi),
            )
        )
    return specs, axes


def blender_pose(specs, axes, angles, base=None):
    """Blender's pose matrices (armature space) for 1-DoF rotations ``angles`` (n,)."""
    base = np.eye(4) if base is None else base
    poses = []
    for k, spec in enumerate(specs):
        basis = mat4(R.quat_from_axis_angle(UNIT[axes[k]], angles[k]), np.zeros(3))
        if k == 0:
            poses.append(base @ spec.rest_matrix @ basis)
        else:
            parent = specs[k - 1]
            poses.append(poses[-1] @ np.linalg.inv(parent.rest_matrix) @ spec.rest_matrix @ basis)
    return poses


def same_rotation(q1, q2, atol=1e-9) -> bool:
    return min(np.abs(q1 - q2).max(), np.abs(q1 + q2).max()) < atol


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 7), connected=st.booleans())
def test_mapped_skeleton_reproduces_blender_pose(seed, n, connected):
    rng = np.random.default_rng(seed)
    specs, axes = random_chain(rng, n, connected)
    rm = rigmap.build_rig_map(specs)
    angles = rng.uniform(-math.pi, math.pi, n)
    obj_q = random_quat(rng)
    parent_pose_q, parent_rest_q = random_quat(rng), random_quat(rng)
    base_q = R.quat_multiply(parent_pose_q, R.quat_conjugate(parent_rest_q))  # what rig.base_rotation returns
    poses = blender_pose(specs, axes, angles, base=mat4(base_q, np.zeros(3)))
    # orientation of the tip bone (object transform on the left)
    tip_world = R.quat_multiply(obj_q, rigmap.quat_from_matrix(poses[-1]))
    assert same_rotation(rm.tip_world(angles, obj_q, base_q), tip_world, 1e-8)
    # every joint's position: ERIK's ρ_k (from the root head) vs Blender's pose heads
    fk = erik.forward_kinematics(rm.skeleton, angles)
    head0 = specs[0].rest_matrix[:3, 3]
    B = rot_matrix(base_q)
    for k in range(n):
        assert np.allclose(B @ (fk.positions[k]) + B @ head0, poses[k][:3, 3], atol=1e-8)
    tip_pose = poses[-1] @ np.linalg.inv(specs[-1].rest_matrix) @ np.append(specs[-1].tail, 1.0)
    assert np.allclose(B @ (fk.positions[n] + head0), tip_pose[:3], atol=1e-8)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 6))
def test_solver_target_is_the_end_orientation(seed, n):
    """τ = (O·B)⁻¹ · τ_world · M⁻¹ turns the tip's world orientation into ERIK's Ω_{N-1}."""
    rng = np.random.default_rng(seed)
    specs, _ = random_chain(rng, n)
    rm = rigmap.build_rig_map(specs)
    angles = rng.uniform(-math.pi, math.pi, n)
    obj_q, base_q = random_quat(rng), random_quat(rng)
    tau = rm.solver_target(rm.tip_world(angles, obj_q, base_q), obj_q, base_q)
    omega = erik.forward_kinematics(rm.skeleton, angles).orientations[-1]
    assert same_rotation(tau, omega, 1e-8)


def test_angles_basis_round_trip(rng):
    specs, _ = random_chain(rng, 5)
    rm = rigmap.build_rig_map(specs)
    angles = rng.uniform(-math.pi + 1e-6, math.pi, (50, 5))
    for a in angles:
        assert np.allclose(rm.angles_from_basis(rm.basis_from_angles(a)), a, atol=1e-9)


def test_twist_angle_extracts_the_axis_component(rng):
    # a rotation about the axis composed with a swing about a perpendicular axis:
    # the twist about the axis is the swing-twist decomposition's twist
    for _ in range(20):
        theta = rng.uniform(-3, 3)
        q = R.quat_from_axis_angle((0, 0, 1), theta)
        assert abs(R.twist_angle(tuple(q), (0.0, 0.0, 1.0)) - theta) < 1e-12
        swing = R.quat_from_axis_angle((1, 0, 0), 0.3)
        assert abs(R.twist_angle(tuple(R.quat_multiply(q, swing)), (0.0, 0.0, 1.0)) - theta) < 0.2


def test_limits_and_axes_carried_into_skeleton(rng):
    specs, axes = random_chain(rng, 4)
    rm = rigmap.build_rig_map(specs, name="arm")
    sk = rm.skeleton
    assert sk.names == [s.name for s in specs]
    for k, spec in enumerate(specs):
        assert sk.lower[k] == pytest.approx(spec.limits_rad[0]) and sk.upper[k] == pytest.approx(spec.limits_rad[1])
        # RA_k = M_k a_k
        assert np.allclose(sk.axes[k], rot_matrix(rigmap.quat_from_matrix(spec.rest_matrix)) @ np.array(UNIT[axes[k]]))
    no_limits = rigmap.build_rig_map([rigmap.BoneSpec(**{**specs[0].__dict__, "limits_rad": None})])
    assert no_limits.skeleton.lower[0] == -math.pi and no_limits.skeleton.upper[0] == math.pi


def test_quat_from_matrix_handles_scale_and_every_branch(rng):
    for _ in range(200):
        q = random_quat(rng)
        q = q if q[0] >= 0 else -q
        m = rot_matrix(q) * rng.uniform(0.1, 3.0, 3)  # scaled columns
        assert same_rotation(rigmap.quat_from_matrix(m), q, 1e-9)
    for q in ([0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]):  # half turns: w = 0
        assert same_rotation(rigmap.quat_from_matrix(rot_matrix(np.array(q, float))), np.array(q, float), 1e-12)


def test_zero_scale_rest_matrix_is_a_skeleton_error(rng):
    specs, _ = random_chain(rng, 2)
    flat = specs[0].rest_matrix.copy()
    flat[:3, 0] = 0.0  # a bone scaled to zero along X
    specs[0] = rigmap.BoneSpec(**{**specs[0].__dict__, "rest_matrix": flat})
    with pytest.raises(erik.SkeletonError, match=r"zero-length column \(zero scale\)"):
        rigmap.build_rig_map(specs)
    with pytest.raises(erik.SkeletonError, match="zero scale"):
        rigmap.quat_from_matrix(np.zeros((4, 4)))


@pytest.mark.parametrize(
    "change, message",
    [
        ({"free_axes": ("X", "Z")}, "2 free IK axes (X, Z)"),
        ({"free_axes": ()}, "every IK axis is locked"),
        ({"chosen_axis": "W"}, "unknown axis 'W'"),
        ({"limits_rad": (1.0, -1.0)}, "invalid limits"),
    ],
)
def test_unmappable_bones_say_what_to_change(rng, change, message):
    specs, _ = random_chain(rng, 3)
    specs[1] = rigmap.BoneSpec(**{**specs[1].__dict__, **change})
    with pytest.raises(erik.SkeletonError, match=message.replace("(", r"\(").replace(")", r"\)")) as exc:
        rigmap.build_rig_map(specs)
    assert "bone1" in str(exc.value)


def test_chosen_axis_overrides_ik_locks(rng):
    specs, _ = random_chain(rng, 2)
    specs[0] = rigmap.BoneSpec(**{**specs[0].__dict__, "free_axes": ("X", "Y", "Z"), "chosen_axis": "Z"})
    rm = rigmap.build_rig_map(specs)
    assert np.allclose(rm.local_axes[0], (0, 0, 1))


def test_chain_errors(rng):
    with pytest.raises(erik.SkeletonError, match="empty"):
        rigmap.build_rig_map([])
    specs, _ = random_chain(rng, 3)
    specs[2] = rigmap.BoneSpec(**{**specs[2].__dict__, "inherits_rotation": False})
    with pytest.raises(erik.SkeletonError, match="does not inherit"):
        rigmap.build_rig_map(specs)
    specs, _ = random_chain(rng, 2)
    specs[1] = rigmap.BoneSpec(**{**specs[1].__dict__, "tail": specs[1].rest_matrix[:3, 3]})
    with pytest.raises(erik.SkeletonError, match="zero length"):
        rigmap.build_rig_map(specs)


# --- the chain as erik.rig_model.Rig (issue 13 item 1: one rig model) --------------------------


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 7), connected=st.booleans())
def test_rig_fields_are_the_bones_rest_frames(seed, n, connected):
    """R_k = Rest_{k-1}⁻¹ Rest_k, t_k = Rest_{k-1}⁻¹ (head_k − head_{k-1}), e = the tip bone's tail, aim +Y."""
    rng = np.random.default_rng(seed)
    specs, axes = random_chain(rng, n, connected)
    r = rigmap.build_rig_map(specs, symmetric_endpoint=False).rig
    for k, spec in enumerate(specs):
        rest = spec.rest_matrix
        parent = specs[k - 1].rest_matrix if k else np.eye(4)
        local = np.linalg.inv(parent) @ rest  # the bone's rest transform in its parent's rest frame
        assert np.allclose(rot_matrix(r.rest_rotations[k]), local[:3, :3], atol=1e-9)
        assert np.allclose(r.rest_translations[k], local[:3, 3], atol=1e-9)
        assert np.allclose(r.local_axes[k], UNIT[axes[k]])
    tail_local = np.linalg.inv(specs[-1].rest_matrix) @ np.append(specs[-1].tail, 1.0)
    assert np.allclose(r.end_segment, tail_local[:3], atol=1e-9)
    assert np.allclose(r.end_segment[[0, 2]], 0.0, atol=1e-9) and r.end_segment[1] > 0  # along the bone's +Y
    assert np.allclose(r.aim_axis, (0.0, 1.0, 0.0))
    assert r.symmetric_endpoint is False and r.zero_rule == "bind"


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 7), connected=st.booleans())
def test_erik_forward_kinematics_on_the_rig_is_blenders_pose(seed, n, connected):
    """erik's FK on Rig.skeleton (Ω_k · M_k, ρ_k) = Blender's 4×4 pose chain = Rig.forward."""
    rng = np.random.default_rng(seed)
    specs, axes = random_chain(rng, n, connected)
    rm = rigmap.build_rig_map(specs)
    angles = rng.uniform(-math.pi, math.pi, n)
    poses = blender_pose(specs, axes, angles)
    fk = erik.forward_kinematics(rm.skeleton, angles)
    head0 = specs[0].rest_matrix[:3, 3]
    for k in range(n):
        omega_m = R.quat_multiply(fk.orientations[k], rm.rig.cumulative_rest[k])
        assert np.allclose(rot_matrix(omega_m), poses[k][:3, :3], atol=1e-9)
        assert np.allclose(fk.positions[k] + head0, poses[k][:3, 3], atol=1e-9)
    tip_q, end = rm.rig.forward(angles)
    assert np.allclose(rot_matrix(tip_q), poses[-1][:3, :3], atol=1e-9)
    tail_pose = poses[-1] @ np.linalg.inv(specs[-1].rest_matrix) @ np.append(specs[-1].tail, 1.0)
    assert np.allclose(end, tail_pose[:3], atol=1e-9)


def test_a_bone_that_is_not_the_childs_parent_is_refused(rng):
    specs, _ = random_chain(rng, 3)
    specs = [rigmap.BoneSpec(**{**s.__dict__, "parent": specs[k - 1].name if k else ""}) for k, s in enumerate(specs)]
    rigmap.build_rig_map(specs)  # a true chain passes
    specs[2] = rigmap.BoneSpec(**{**specs[2].__dict__, "parent": "elbow"})
    with pytest.raises(erik.SkeletonError, match=r"bone 'bone2' is not a child of 'bone1' \(its parent is elbow\)"):
        rigmap.build_rig_map(specs)


def test_symmetric_declaration_and_frame_reach_the_rig(rng):
    specs, _ = random_chain(rng, 2)
    assert rigmap.build_rig_map(specs).rig.symmetric_endpoint is None
    assert rigmap.build_rig_map(specs, symmetric_endpoint=True).rig.symmetric_endpoint is True
    frame = rigmap.RigFrame(rotation=random_quat(rng), translation=(1.0, 2.0, 3.0), scale=2.0, up_axis="Z")
    assert rigmap.build_rig_map(specs, frame=frame).rig.frame is frame


def test_usd_joint_names_as_blenders_exporter_writes_them():
    assert rigmap.chain_joint_names(["upper.arm", "2nd", "a.b-c", "ok_1"]) == ("upper_arm", "_2nd", "a_b_c", "ok_1")
    with pytest.raises(erik.SkeletonError, match="bones 'a.b' and 'a-b' both export as USD joint 'a_b'; rename one"):
        rigmap.chain_joint_names(["a.b", "a-b"])
