"""URDF reader: the rig it makes against an independent forward kinematics, and every refusal.

The reference FK below is written apart from erik: its own XML walk (ElementTree), 4x4
homogeneous matrices of URDF's definition (origin = Trans(xyz) · Rz(yaw) · Ry(pitch) ·
Rx(roll), a revolute joint turns its child by Rodrigues(axis, θ) after the origin), numpy
only. It is checked against ``Rig.forward`` (the rest transforms) and the solver's chain
(``erik.forward_kinematics`` of ``rig.skeleton``, conventions §7) on random angles, on the
hand-written URDFs of tests/data/urdf (never skipped) and on published arms shipped in the
rtb-data package (MIT licence; skipped when it is absent).
"""

from __future__ import annotations

import csv
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import erik
from erik.errors import ErikError, FileFormatError
from erik.io.robot_csv import read_robot_csv
from erik.io.urdf import is_urdf, read_urdf

DATA = pathlib.Path(__file__).parent / "data" / "urdf"
TILTED = DATA / "tilted_arm.urdf"
TWO_ARMS = DATA / "two_arms.urdf"
TOL = 1e-9


# --- the independent reference -------------------------------------------------------------


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=float)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def _homog(rot: np.ndarray, trans: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = trans
    return t


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


class ReferenceChain:
    """The chain root → tip of a URDF file by its own walk; FK as 4x4 matrices."""

    def __init__(self, path: pathlib.Path, root: str, tip: str) -> None:
        robot = ET.parse(path).getroot()
        by_child = {j.find("child").get("link"): j for j in robot.findall("joint")}
        chain = []
        link = tip
        while link != root:
            j = by_child[link]
            chain.append(j)
            link = j.find("parent").get("link")
        self.steps = []  # (origin 4x4, axis or None)
        for j in reversed(chain):
            o = j.find("origin")
            xyz = _floats(o.get("xyz") if o is not None else None, "0 0 0")
            r, p, y = _floats(o.get("rpy") if o is not None else None, "0 0 0")
            origin = _homog(_rz(y) @ _ry(p) @ _rx(r), xyz)
            moving = j.get("type") in ("revolute", "continuous")
            a = j.find("axis")
            axis = _floats(a.get("xyz") if a is not None else None, "1 0 0") if moving else None
            self.steps.append((j.get("name"), origin, axis))
        self.names = [n for n, _, a in self.steps if a is not None]

    def forward(self, angles: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """The tip link's pose (4x4) in the root link's frame and each moving joint's frame (4x4)."""
        t = np.eye(4)
        frames = []
        k = 0
        for _, origin, axis in self.steps:
            t = t @ origin
            if axis is not None:
                frames.append(t.copy())
                t = t @ _homog(_rodrigues(axis, float(angles[k])), np.zeros(3))
                k += 1
        return t, frames


def _matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z) — the textbook formula, not erik's."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(m)
    if tr > 0:
        s = 2 * math.sqrt(1 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * math.sqrt(1 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def _same_rotation(a: np.ndarray, b: np.ndarray) -> float:
    """Largest entry difference of two quaternions up to sign."""
    return float(min(np.abs(a - b).max(), np.abs(a + b).max()))


def check_against_reference(path: pathlib.Path, root: str | None = None, tip: str | None = None, samples: int = 25):
    """Rig.forward and the solver's chain agree with the reference FK to TOL on random angles."""
    src = read_urdf(path, root=root, tip=tip)
    rig = src.draft.complete()
    ref = ReferenceChain(path, src.root, src.tip)
    assert list(rig.names) == ref.names
    rng = np.random.default_rng(13)
    worst = 0.0
    for s in range(samples):
        theta = np.zeros(rig.n_joints) if s == 0 else rng.uniform(-math.pi, math.pi, rig.n_joints)
        tip_ref, frames = ref.forward(theta)
        q_tip, p_tip = rig.forward(theta)
        # (a) the rig's own composition of rest transforms: the tip link's pose.
        worst = max(worst, np.abs(_matrix(q_tip) - tip_ref[:3, :3]).max(), np.abs(p_tip - tip_ref[:3, 3]).max())
        # (b) the solver's chain (conventions §7): Ω_{n-1} = τ_tip · M_{n-1}^-1, positions from joint 0.
        pose = erik.forward_kinematics(rig.skeleton, theta)
        want = rig.solver_target(_quat(tip_ref[:3, :3]))
        worst = max(worst, _same_rotation(pose.orientations[-1], want))
        origin0 = frames[0][:3, 3]
        for k, f in enumerate(frames):
            worst = max(worst, np.abs(pose.positions[k] + origin0 - f[:3, 3]).max())
        worst = max(worst, np.abs(pose.positions[-1] + origin0 - tip_ref[:3, 3]).max())
    assert worst <= TOL, f"{path.name}: largest difference {worst:.3g}"
    return src, rig, worst


# --- hand-written URDFs (never skipped) ------------------------------------------------------


def test_tilted_arm_matches_reference_fk():
    src, rig, _ = check_against_reference(TILTED)
    assert (src.root, src.tip) == ("world", "tool")
    assert rig.names == ("pan", "lift", "elbow", "roll", "flex")
    assert src.chain_links[0] == "world" and src.chain_links[-1] == "tool"
    assert "bracket_a" in src.joint_names and "hand" in src.link_names


def test_tilted_arm_draft_fields():
    src = read_urdf(TILTED)
    d = src.draft
    assert d.missing() == []
    assert d.zero_rule == "urdf"
    assert d.axis_sources == ("urdf",) * 5
    assert d.frame.up_axis == "Z" and d.frame.meters_per_unit == 1.0
    np.testing.assert_allclose(d.aim_axis, [0, 0, 1])
    # limits in radians as written; the continuous joint spans a full turn
    np.testing.assert_allclose(d.lower, [-2.5, -0.4, -1.9, -math.pi, -0.7])
    np.testing.assert_allclose(d.upper, [1.2, 2.1, 0.3, math.pi, 1.6])
    # the unnormalised axis "0 2 0" is unit; "flex" without <axis> takes URDF's +X (turned into the tool frame)
    np.testing.assert_allclose(np.linalg.norm(d.local_axes, axis=1), 1.0)
    np.testing.assert_allclose(d.local_axes[2], [0, 1, 0], atol=1e-15)
    # the end point is the tool link's origin: at the zero pose the end segment reaches it
    assert d.end_segment is not None and np.linalg.norm(d.end_segment) > 0.05
    assert "tilted_arm.urdf" in d.source and "world → tool" in d.source


def test_fixed_joint_folded_into_the_next_rest_transform():
    """t_k, R_k of 'elbow' are bracket_a ∘ bracket_b ∘ elbow's origin in the frame of 'lift'."""
    d = read_urdf(TILTED).draft
    fold = (
        _homog(_ry(0.3), [0.25, 0, 0.02])
        @ _homog(_rz(0.9) @ _rx(-0.2), [0, 0.04, 0])
        @ _homog(_rz(-0.6) @ _ry(0.5) @ _rx(0.4), [0.01, 0, 0.05])
    )
    np.testing.assert_allclose(d.rest_translations[2], fold[:3, 3], atol=1e-15)
    assert _same_rotation(d.rest_rotations[2], _quat(fold[:3, :3])) < 1e-15
    # the root joint's rest transform holds the fixed world → base_link joint
    first = _homog(_rz(0.7), [0.5, -0.2, 0.1]) @ _homog(_rz(0.3) @ _ry(-0.2) @ _rx(0.1), [0, 0, 0.15])
    np.testing.assert_allclose(d.rest_translations[0], first[:3, 3], atol=1e-15)


@pytest.mark.parametrize(
    "root, tip, names",
    [
        ("base", "r_hand", ("waist", "r_pitch", "r_yaw", "r_elbow")),
        ("torso", "r_hand", ("r_pitch", "r_yaw", "r_elbow")),
        ("base", "l_hand", ("waist", "l_pitch", "l_yaw", "l_elbow")),
        ("torso", "l_arm", ("l_pitch", "l_yaw")),
        ("base", "camera", ("waist",)),
    ],
)
def test_branch_chosen_with_root_and_tip(root, tip, names):
    src, rig, _ = check_against_reference(TWO_ARMS, root=root, tip=tip)
    assert rig.names == names
    assert (src.root, src.tip) == (root, tip)


def test_root_alone_picks_the_single_leaf_below_it():
    src = read_urdf(TWO_ARMS, root="r_shoulder")
    assert (src.tip, src.draft.names) == ("r_hand", ("r_yaw", "r_elbow"))


def test_a_fixed_only_leaf_is_not_a_branch():
    """The camera hangs from the torso by a fixed joint: below 'l_pitch' the tree is a chain."""
    with pytest.raises(FileFormatError) as info:
        read_urdf(TWO_ARMS)
    msg = str(info.value)
    assert "'l_finger', 'r_hand'" in msg and "camera" not in msg


def test_tip_frame_is_the_end_point_with_trailing_fixed_rotation():
    """The tool's rpy after the last joint is carried by the tip: Rig.forward is the tool link's pose."""
    src = read_urdf(TILTED)
    rig = src.draft.complete()
    ref = ReferenceChain(TILTED, "world", "tool")
    theta = np.array([0.3, -0.2, 0.1, 1.0, -0.5])
    q, p = rig.forward(theta)
    tip, _ = ref.forward(theta)
    np.testing.assert_allclose(_matrix(q), tip[:3, :3], atol=TOL)
    np.testing.assert_allclose(p, tip[:3, 3], atol=TOL)
    np.testing.assert_allclose(_matrix(rig.tip_orientation(rig.solver_target(q))), tip[:3, :3], atol=TOL)


def test_is_urdf():
    assert is_urdf("robot.URDF") and not is_urdf("robot.usda")


# --- published arms in rtb-data (skipped when the package is absent) ------------------------

PUBLISHED = [
    ("xacro/kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf", 7, "tool0"),
    ("xacro/abb_irb140_description/urdf/irb140.urdf", 6, "tool0"),
    ("xacro/lynxmotion_al5d_description/urdf/al5d_robot.urdf", 4, "link4"),
    ("xacro/unimation_puma560_description/urdf/puma560_robot.urdf", 6, "link7"),
    ("xacro/kuka_description/kuka_kr210/urdf/kr210l150.urdf", 6, "tool0"),
]


@pytest.mark.parametrize("rel, n, tip", PUBLISHED, ids=[pathlib.Path(r).stem for r, _, _ in PUBLISHED])
def test_published_arm_matches_reference_fk(rel, n, tip):
    rtbdata = pytest.importorskip("rtbdata")
    path = pathlib.Path(rtbdata.__file__).parent / rel
    src, rig, worst = check_against_reference(path, samples=40)
    assert rig.n_joints == n and src.tip == tip
    assert worst <= TOL


def test_published_arm_range_beyond_one_turn_is_narrowed_with_a_note():
    rtbdata = pytest.importorskip("rtbdata")
    path = pathlib.Path(rtbdata.__file__).parent / PUBLISHED[1][0]
    src = read_urdf(path)
    k = src.draft.names.index("joint_6")
    assert (src.draft.lower[k], src.draft.upper[k]) == (-math.pi, math.pi)
    assert any("joint 'joint_6': range [-400.0°, 400.0°] is more than one turn" in n for n in src.notes)
    # joint_1 is written ±3.1416 (π rounded): narrowed without a note
    assert not any("'joint_1'" in n for n in src.notes)


def test_attributes_urdf_allows_are_read(tmp_path):
    """A continuous joint's <limit effort velocity>, <dynamics>, <safety_controller> and a
    namespaced attribute (a tool's extension) are not typos."""
    extra = (
        '<axis xyz="0 1 0" drake:note="x"/><limit effort="1" velocity="2"/><dynamics damping="0.1"/>'
        '<safety_controller soft_lower_limit="-1" soft_upper_limit="1" k_velocity="1"/>'
    )
    src = read_urdf(_write(tmp_path, _ARM.format(type="continuous", extra=extra)))
    assert (src.draft.lower[1], src.draft.upper[1]) == (-math.pi, math.pi)


def test_a_typo_off_the_chain_does_not_refuse_the_file(tmp_path):
    """The checks of a joint's attributes and bounds are for the chain's joints: a wheel
    hung off it with <limit effort velocity/> (URDF reads [0, 0]) or a typo does not stop
    --root/--tip choosing the arm; on the chain the same is refused."""
    text = """<?xml version="1.0"?>
<robot name="r">
  <link name="a"/><link name="b"/><link name="c"/><link name="wheel"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint>
  <joint name="w" type="revolute"><parent link="a"/><child link="wheel"/>
    <axis xyz="0 1 0" xmlns="http://example.org/x"/><limit effort="1" velocity="2" lowr="-1"/></joint>
</robot>
"""
    src = read_urdf(_write(tmp_path, text), root="a", tip="c")
    assert src.draft.names == ("j1", "j2")
    with pytest.raises(FileFormatError, match=r"line 9, column 53: joint 'w': <limit> has no attribute 'lowr'"):
        read_urdf(_write(tmp_path, text, "w.urdf"), root="a", tip="wheel")


def test_urdf_1_1_quaternion_origin_is_refused_with_the_fix(tmp_path):
    text = _ARM.format(type="continuous", extra='<origin quat_xyzw="0 0 0 1"/>')
    with pytest.raises(FileFormatError, match=r"<origin quat_xyzw> is not read by erik: write the rotation as rpy"):
        read_urdf(_write(tmp_path, text))


@pytest.mark.parametrize(
    "lower, upper, kept",
    [
        (0.0, 6.5, (0.0, 2.0 * math.pi)),  # about the middle it would be [0.108, 6.392]: 0 outside
        (-6.5, 0.0, (-2.0 * math.pi, 0.0)),
        (-7.0, 7.0, (-math.pi, math.pi)),  # the middle's turn already holds 0
        (-1.0, 9.0, (0.0, 2.0 * math.pi)),  # the middle's turn moved down to reach 0
        (1.0, 8.0, (4.5 - math.pi, 4.5 + math.pi)),  # 0 not in the range: about the middle
    ],
)
def test_range_beyond_one_turn_keeps_a_turn_holding_the_urdf_zero(tmp_path, lower, upper, kept):
    text = _ARM.format(type="revolute", extra=f'<axis xyz="1 0 0"/><limit lower="{lower}" upper="{upper}"/>')
    src = read_urdf(_write(tmp_path, text))
    lo, hi = src.draft.lower[1], src.draft.upper[1]
    assert lo == pytest.approx(kept[0], abs=1e-12) and hi == pytest.approx(kept[1], abs=1e-12)
    assert lower <= lo and hi <= upper and hi - lo == pytest.approx(2.0 * math.pi)
    if lower <= 0.0 <= upper:
        assert lo <= 0.0 <= hi
    assert any("'j2'" in n and "more than one turn" in n for n in src.notes)


# --- refusals: one line each, naming the file and the place -----------------------------------

_ARM = """<?xml version="1.0"?>
<robot name="r">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
  <joint name="j2" type="{type}"><parent link="b"/><child link="c"/>{extra}</joint>
</robot>
"""


def _write(tmp_path, text, name="r.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "kind, extra, where, message",
    [
        ("revolute", "", "line 6, column 3", "revolute joint 'j2' has no <limit lower=... upper=...> [rad]"),
        (
            "prismatic",
            '<limit lower="0" upper="1"/>',
            "line 6, column 3",
            "joint 'j2' is prismatic: erik's chain takes revolute",
        ),
        ("floating", "", "line 6, column 3", "joint 'j2' is floating"),
        ("planar", "", "line 6, column 3", "joint 'j2' is planar"),
        ("screw", "", "line 6, column 3", "joint 'j2': unknown type 'screw'"),
        (
            "revolute",
            '<limit lower="1" upper="-1"/>',
            "line 6, column 3",
            "joint 'j2': <limit lower=1> is above upper=-1",
        ),
        ("continuous", '<mimic joint="j1"/>', "line 6, column 3", "joint 'j2' mimics joint 'j1'"),
        ("continuous", '<axis xyz="0 0 0"/>', "line 6, column 73", "joint 'j2': <axis xyz> is zero"),
        # a typo'd attribute would silently take URDF's default (+X, a zero offset, 0 rad)
        (
            "continuous",
            '<axis xzy="0 1 0"/>',
            "line 6, column 73",
            "<axis> has no attribute 'xzy' (URDF's <axis> takes xyz)",
        ),
        ("continuous", '<origin xzy="0 0 1"/>', "line 6, column 73", "<origin> has no attribute 'xzy'"),
        ("revolute", '<limit lowr="-1" upper="1"/>', "line 6, column 71", "<limit> has no attribute 'lowr'"),
        ("revolute", '<limit effort="1" velocity="1"/>', "line 6, column 71", "<limit> has neither lower= nor upper="),
        (
            "continuous",
            '<axis xyz="0 1 0"/><axis xyz="1 0 0"/>',
            "line 6, column 92",
            "has a second <axis>; URDF takes one",
        ),
        ("continuous", '<axis xyz="0 1"/>', "line 6, column 73", "<axis xyz='0 1'>: expected 3 finite numbers"),
        ("continuous", '<origin rpy="0 x 0"/>', "line 6, column 73", "<origin rpy='0 x 0'>: expected 3 finite"),
        ("continuous", '<limit lower="nan" upper="1"/>', "line 6, column 73", "<limit lower='nan'>: expected a finite"),
    ],
)
def test_joint_refusals(tmp_path, kind, extra, where, message):
    p = _write(tmp_path, _ARM.format(type=kind, extra=extra))
    with pytest.raises(FileFormatError) as info:
        read_urdf(p)
    err = info.value
    assert (err.path, err.where) == (str(p), where)
    assert message in err.problem
    assert "\n" not in str(err)


def test_refused_joint_off_the_chain_is_ignored(tmp_path):
    p = _write(tmp_path, _ARM.format(type="prismatic", extra='<limit lower="0" upper="1"/>'))
    assert read_urdf(p, tip="b").draft.names == ("j1",)


@pytest.mark.parametrize(
    "text, where, message",
    [
        ('<robot name="r">\n  <link name="a">\n</robot>\n', "line 3, column 3", "not valid XML: mismatched tag"),
        ("", "line 1, column 1", "not valid XML: no element found"),
        ('<?xml version="1.0"?>\n<sdf/>\n', "line 2, column 1", "not a URDF file: the root element is <sdf>"),
        (
            '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">\n <xacro:macro name="m"/>\n</robot>',
            "line 2, column 2",
            "this is a xacro file; expand it first (xacro r.urdf > robot.urdf)",
        ),
        ('<robot><link name="a"/><link name="a"/></robot>', "line 1, column 24", "link 'a' is defined twice"),
        (
            '<robot><link name="a"/><joint name="j" type="fixed"><parent link="a"/><child link="z"/></joint></robot>',
            "line 1, column 24",
            "joint 'j': link 'z' is not defined",
        ),
        (
            '<robot><link name="a"/><joint name="j" type="fixed"><parent link="a"/></joint></robot>',
            "line 1, column 24",
            "joint 'j': no <child link=...>",
        ),
        ("<robot/>", "line 1, column 1", "the robot has no <link>"),
    ],
)
def test_file_refusals(tmp_path, text, where, message):
    p = _write(tmp_path, text)
    with pytest.raises(FileFormatError) as info:
        read_urdf(p)
    assert (info.value.where, str(info.value.path)) == (where, str(p))
    assert message in info.value.problem
    assert "\n" not in str(info.value)


def test_malformed_xml_printed_as_file_line_column(tmp_path):
    p = _write(tmp_path, '<robot name="r">\n  <link name="a">\n</robot>\n')
    with pytest.raises(FileFormatError) as info:
        read_urdf(p)
    assert str(info.value) == f"{p}:3:3: not valid XML: mismatched tag"


@pytest.mark.parametrize(
    "root, tip, message",
    [
        (
            None,
            None,
            "the robot's tree branches below link 'base': leaf links 'l_finger', 'r_hand'; "
            "choose the chain with --root LINK --tip LINK",
        ),
        ("nowhere", None, "--root nowhere: no link of that name; links: 'base', 'torso'"),
        (None, "r_elbow", "--tip r_elbow: no link of that name ('r_elbow' is a joint; --tip takes a link name)"),
        ("r_arm", "l_hand", "--tip l_hand: link 'l_hand' is not below link 'r_arm' (--root)"),
        ("torso", "camera", "no revolute or continuous joint between link 'torso' and link 'camera' (--root/--tip)"),
        ("base", "l_finger", "joint 'l_grip' is prismatic"),
    ],
)
def test_chain_refusals(root, tip, message):
    with pytest.raises(FileFormatError) as info:
        read_urdf(TWO_ARMS, root=root, tip=tip)
    assert message in str(info.value)
    assert str(info.value).startswith(str(TWO_ARMS))
    assert "\n" not in str(info.value)


def test_two_roots_and_loops_refused(tmp_path):
    two = _write(tmp_path, '<robot><link name="a"/><link name="b"/></robot>', "two.urdf")
    with pytest.raises(FileFormatError, match=r"more than one root link \('a', 'b'\)"):
        read_urdf(two)
    loop = _write(
        tmp_path,
        '<robot><link name="a"/><link name="b"/>'
        '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>'
        '<joint name="k" type="fixed"><parent link="b"/><child link="a"/></joint></robot>',
        "loop.urdf",
    )
    with pytest.raises(FileFormatError, match="no root link"):
        read_urdf(loop)


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError):
        read_urdf(tmp_path / "absent.urdf")


def test_errors_are_erik_errors(tmp_path):
    p = _write(tmp_path, "<robot")
    with pytest.raises(ErikError):
        read_urdf(p)


def test_published_arm_hand_computed_poses():
    """KUKA LBR iiwa 14: tool0 straight up at zero (0.36 + 0.42 + 0.4 + 0.126 m); A2 at +90° lays it along +X."""
    rtbdata = pytest.importorskip("rtbdata")
    rig = read_urdf(pathlib.Path(rtbdata.__file__).parent / PUBLISHED[0][0]).draft.complete()
    q, p = rig.forward(np.zeros(7))
    np.testing.assert_allclose(p, [0.0, 0.0, 1.306], atol=1e-12)
    assert _same_rotation(q, np.array([1.0, 0.0, 0.0, 0.0])) < 1e-12
    q, p = rig.forward(np.array([0.0, math.pi / 2, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(
        p, [0.946 - 0.00043624, 0.0, 0.36 - 0.00043624], atol=1e-12
    )  # A2 sits at x = -0.00043624
    np.testing.assert_allclose(_matrix(q) @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # the tool's +Z (aim) along +X


# --- end to end: posture CSV + URDF → erik warp → robot CSV → erik stream --dry-run -----------


def _write_postures(tmp_path, rig, rng, n_postures=3):
    """A posture CSV in degrees, postures inside half the limits."""
    lines = ["name," + ",".join(f"{n}_deg" for n in rig.names)]
    for i in range(n_postures):
        post = np.degrees(rng.uniform(rig.lower, rig.upper) * 0.5)
        lines.append(f"p{i}," + ",".join(f"{v:.4f}" for v in post))
    (tmp_path / "postures.csv").write_text("\n".join(lines) + "\n")


def _warp_and_stream(tmp_path, urdf: pathlib.Path, rng, capsys):
    """erik warp (posture CSV, --skeleton URDF) → robot CSV → erik stream --dry-run; the worst converged error [deg]."""
    from erik.cli.main import main

    src = read_urdf(urdf)
    rig = src.draft.complete()
    ref = ReferenceChain(urdf, src.root, src.tip)
    _write_postures(tmp_path, rig, rng)
    # targets: tip link orientations of poses inside the limits, by the independent FK
    goals = [rng.uniform(rig.lower, rig.upper) * 0.8 for _ in range(4)]
    targets = [_quat(ref.forward(g)[0][:3, :3]) for g in goals]
    (tmp_path / "targets.csv").write_text(
        "name,w,x,y,z\n" + "".join(f"t{i}," + ",".join(repr(float(v)) for v in q) + "\n" for i, q in enumerate(targets))
    )
    args = ["warp", str(tmp_path / "postures.csv"), "--skeleton", str(urdf), "-t", str(tmp_path / "targets.csv")]
    args += ["--csv", str(tmp_path / "out.csv"), "--robot-csv", str(tmp_path / "robot.csv"), "--no-symmetric-endpoint"]
    assert main([*args, "-q"]) == 0, capsys.readouterr()
    rows = list(csv.DictReader((tmp_path / "out.csv").open()))
    assert len(rows) == 12
    converged = sum(r["converged"] == "1" for r in rows)
    assert converged >= 9, f"{converged} of 12 converged"  # targets from poses inside the limits: reachable
    worst = 0.0
    for r in rows:
        theta = np.array([float(r[f"{n}_rad"]) for n in ref.names])
        q = _quat(ref.forward(theta)[0][:3, :3])
        t = targets[int(r["target"][1:])]
        if r["converged"] == "1":
            worst = max(worst, math.degrees(2 * math.acos(min(1.0, abs(float(q @ t))))))
    names, _, angles = read_robot_csv(tmp_path / "robot.csv")
    assert names == rig.names and angles.shape == (12, rig.n_joints)
    cal = tmp_path / "robot.calibration.toml"
    cal.write_text(
        '[robot]\nname = "r"\nbaudrate = 115200\n'
        + "".join(
            f'\n[[joint]]\nname = "{n}"\nchannel = {k}\nmin_deg = -180.0\nmax_deg = 180.0\n'
            "pulse_min = 500.0\npulse_max = 2500.0\nrange_deg = 360.0\n"
            for k, n in enumerate(rig.names)
        )
    )
    capsys.readouterr()
    assert main(["stream", str(tmp_path / "robot.csv"), "--calibration", str(cal), "--dry-run", "-q"]) == 0
    assert "dry run:" in capsys.readouterr().out
    return worst


def test_warp_posture_csv_on_urdf_to_stream_dry_run(tmp_path, rng, capsys):
    worst = _warp_and_stream(tmp_path, TILTED, np.random.default_rng(5), capsys)
    print(f"[urdf warp] tilted_arm: converged tip orientation vs target (independent FK) ≤ {worst:.4f}°")
    assert worst <= 0.05, f"converged tip orientation vs target, independent FK: {worst:.4f}°"


def test_warp_published_arm_to_stream_dry_run(tmp_path, capsys):
    rtbdata = pytest.importorskip("rtbdata")
    path = pathlib.Path(rtbdata.__file__).parent / PUBLISHED[0][0]
    worst = _warp_and_stream(tmp_path, path, np.random.default_rng(6), capsys)
    print(f"[urdf warp] lbr_iiwa_14_r820: converged tip orientation vs target (independent FK) ≤ {worst:.4f}°")
    assert worst <= 0.05, f"converged tip orientation vs target, independent FK: {worst:.4f}°"
