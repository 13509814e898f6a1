"""Kinematic model, presets and forward kinematics against hand-computed chains."""

import math

import numpy as np
import pytest

import erik
from erik import Joint, Skeleton, SkeletonError, TargetError


def test_public_names_importable():
    for name in erik.__all__:
        assert getattr(erik, name) is not None


def test_fk_planar_chain_by_hand():
    # two unit links about +X: angles 90° then -90°
    sk = Skeleton((Joint("a", (1, 0, 0), (0, 1, 0), -3, 3), Joint("b", (1, 0, 0), (0, 1, 0), -3, 3)))
    pose = erik.forward_kinematics(sk, [math.pi / 2, -math.pi / 2])
    # after +90° about X, +Y points to +Z; the second link turns back to +Y
    np.testing.assert_allclose(pose.positions, [[0, 0, 0], [0, 0, 1], [0, 1, 1]], atol=1e-12)
    np.testing.assert_allclose(pose.orientations[1], [1, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(pose.bases[1], [math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0], atol=1e-12)


def test_fk_zero_length_segment_and_tilted_axis():
    s = 1 / math.sqrt(2)
    sk = Skeleton(
        (
            Joint("base", (0, 1, 0), (0, 2, 0)),
            Joint("wrist", (0, 0, 1), (0, 0, 0)),  # zero-length segment
            Joint("tilt", (s, s, 0), (0, 1, 0)),  # axis not along X/Y/Z
        )
    )
    a = [0.3, math.pi / 2, math.pi]
    pose = erik.forward_kinematics(sk, a)
    # base: yaw 0.3 about Y leaves (0, 2, 0) in place
    np.testing.assert_allclose(pose.positions[1], [0, 2, 0], atol=1e-12)
    # zero-length segment: joint 2 sits on joint 1
    np.testing.assert_allclose(pose.positions[2], pose.positions[1], atol=1e-12)
    # by hand: R = Ry(0.3) Rz(90°) R_tilt(180°); R_tilt(π) maps +Y to +X (axis (1,1,0)/√2)
    # Rz(90°) maps +X to +Y; Ry(0.3) leaves +Y alone -> tip = (0, 3, 0)
    np.testing.assert_allclose(pose.positions[3], [0, 3, 0], atol=1e-12)
    assert np.all(np.isfinite(pose.orientations))
    np.testing.assert_allclose(np.linalg.norm(pose.orientations, axis=1), 1.0, atol=1e-12)


def test_presets_match_table5():
    expected = {"A": "YXY", "B": "YXZY", "C": "YXXZY", "D": "YXZXY", "E": "YXZXY", "F": "YXXZXY", "G": "YXZXYXZY"}
    wide = {"B", "D"}
    for name, axes in expected.items():
        sk = erik.preset(name)
        assert len(sk) == len(axes)
        for j, ax in zip(sk.joints, axes, strict=False):
            assert np.allclose(j.axis, {"X": (1, 0, 0), "Y": (0, 1, 0), "Z": (0, 0, 1)}[ax])
            assert np.allclose(j.segment, (0, 1, 0))
            lim = math.pi if name in wide else math.pi / 2
            assert j.min_angle == -lim and j.max_angle == lim
        assert sk.is_twister[0] and sk.is_twister[-1]
    cdh = erik.preset("C-DH")
    np.testing.assert_allclose(np.linalg.norm(cdh.segments, axis=1), [10, 30, 30, 0, 40])
    # the last joint is still a twister although the segment before it is zero-length
    assert cdh.is_twister[-1] and not cdh.is_twister[3]
    with pytest.raises(SkeletonError, match="known presets"):
        erik.preset("Q")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(name="j", axis=(0, 0, 0), segment=(0, 1, 0)), "'j': rotation axis is zero"),
        (dict(name="j", axis=(0, float("nan"), 0), segment=(0, 1, 0)), "'j': rotation axis is not finite"),
        (dict(name="j", axis=(0, 1, 0), segment=(0, 1)), "'j': segment must have 3 components"),
        (
            dict(name="j", axis=(0, 1, 0), segment=(0, 1, 0), min_angle=1, max_angle=0),
            "'j': min angle 1.0 > max angle 0.0",
        ),
        (
            dict(name="j", axis=(0, 1, 0), segment=(0, 1, 0), min_angle=-4, max_angle=4),
            r"1.72 rad more than a full turn \(2π\); a joint spans at most one",
        ),
        (dict(name="", axis=(0, 1, 0), segment=(0, 1, 0)), "non-empty string"),
    ],
)
def test_bad_joints_name_the_joint(kwargs, message):
    with pytest.raises(SkeletonError, match=message) as info:
        Joint(**kwargs)
    assert isinstance(info.value, erik.ErikError)


def test_bad_skeletons():
    with pytest.raises(SkeletonError, match="empty"):
        Skeleton(())
    j = Joint("a", (0, 1, 0), (0, 1, 0))
    with pytest.raises(SkeletonError, match="duplicate joint names"):
        Skeleton((j, j))
    with pytest.raises(TargetError, match="expected 2 joint angles"):
        erik.forward_kinematics(Skeleton((j, Joint("b", (1, 0, 0), (0, 1, 0)))), [0.0])


def test_values_are_frozen():
    sk = erik.preset("C")
    with pytest.raises((AttributeError, TypeError)):
        sk.name = "x"
    with pytest.raises(ValueError):
        sk.axes[0, 0] = 5.0
    with pytest.raises(ValueError):
        sk.joints[0].axis[0] = 5.0
    assert sk == erik.preset("C") and hash(sk) == hash(erik.preset("C"))


def test_cli_lists_solvers():
    from click.testing import CliRunner

    from erik.cli.main import cli

    out = CliRunner().invoke(cli, ["solvers"])
    assert out.exit_code == 0
    assert out.output.splitlines()[0].split()[0] == "ccd" and "erik" in out.output
