"""The URDF file as a table of links and joints, each with the line it was written on (docs/urdf.md).

Parser: the standard library's XML parser (``xml.parsers.expat``, the parser under
``xml.etree.ElementTree``), building ``xml.etree.ElementTree`` elements. URDF is a small
XML schema — a ``<robot>`` of ``<link name>`` and ``<joint name type>`` elements with
``<origin>``, ``<parent>``, ``<child>``, ``<axis>``, ``<limit>`` and ``<mimic>`` children
— and erik needs only the kinematic part of it, so a maintained URDF package
(urdfdom_py, yourdfpy, urchin) would add a dependency (and their mesh/transform stacks)
for some forty lines of reading. expat is driven directly rather than through
``ElementTree.parse`` because ElementTree's C parser keeps no line numbers: every message
here names the file, the line and the column (1-based) of the element at fault, and a
malformed file is reported as ``file:line:column: not valid XML: <expat's message>`` at
expat's own position (the ``ParseError.position`` of ElementTree).

Units are the URDF's: metres and radians. An origin's ``rpy`` is fixed-axis roll about X,
then pitch about Y, then yaw about Z: ``R = Rz(yaw) · Ry(pitch) · Rx(roll)``.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
import xml.parsers.expat
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import FileFormatError
from ..rotations import quat_from_axis_angle, quat_multiply

__all__ = ["MOVING_TYPES", "REFUSED_TYPES", "UrdfJoint", "UrdfTree", "parse_urdf", "rpy_to_quat"]

#: Joint types erik maps onto its chain (one rotational degree of freedom).
MOVING_TYPES = ("revolute", "continuous")
#: Joint types erik refuses on the chosen chain (erik's chain is revolute only, docs/conventions.md §1).
REFUSED_TYPES = ("prismatic", "floating", "planar")
_TYPES = MOVING_TYPES + REFUSED_TYPES + ("fixed",)


def rpy_to_quat(rpy: FloatArray) -> FloatArray:
    """URDF ``rpy`` [rad] → unit quaternion (w, x, y, z) of ``Rz(yaw) · Ry(pitch) · Rx(roll)``, shape (4,)."""
    qx = quat_from_axis_angle((1.0, 0.0, 0.0), float(rpy[0]), unit_axis=True)
    qy = quat_from_axis_angle((0.0, 1.0, 0.0), float(rpy[1]), unit_axis=True)
    qz = quat_from_axis_angle((0.0, 0.0, 1.0), float(rpy[2]), unit_axis=True)
    return np.asarray(quat_multiply(qz, quat_multiply(qy, qx)), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class UrdfJoint:
    """One ``<joint>`` as the file writes it.

    Attributes:
        name: The joint's name.
        type: "revolute", "continuous", "fixed", "prismatic", "floating" or "planar".
        parent: The parent link's name.
        child: The child link's name.
        origin_rotation: The origin's rotation (w, x, y, z), shape (4,), in the parent link's frame.
        origin_translation: The origin's ``xyz`` [m], shape (3,), in the parent link's frame.
        axis: The ``<axis xyz>`` in the joint's frame, unit, shape (3,) (default +X, URDF's).
        lower: ``<limit lower>`` [rad] (NaN when the joint has no ``<limit>``).
        upper: ``<limit upper>`` [rad] (NaN when the joint has no ``<limit>``).
        mimic: The joint it mimics (``<mimic joint>``), or "".
        line: The line of its ``<joint>`` tag (1-based).
        column: The column of its ``<joint>`` tag (1-based).
        problems: (place, message) of what would make erik read it wrong — an attribute
            its elements do not take, a second ``<axis>``, a revolute ``<limit>`` without
            bounds — refused by ``erik.io.urdf.read_urdf`` when the joint is on the chain.
    """

    name: str
    type: str
    parent: str
    child: str
    origin_rotation: FloatArray
    origin_translation: FloatArray
    axis: FloatArray
    lower: float
    upper: float
    mimic: str
    line: int
    column: int = 0
    problems: tuple[tuple[str, str], ...] = ()

    @property
    def where(self) -> str:
        """``line L, column C`` of its ``<joint>`` tag, for messages."""
        return f"line {self.line}, column {self.column}"


@dataclass(frozen=True, eq=False)
class UrdfTree:
    """The links and joints of a URDF file.

    Attributes:
        path: The file.
        robot_name: ``<robot name>``.
        link_names: Every link, in file order.
        link_lines: The line of each link's tag, same order.
        joints: Every joint, in file order.
    """

    path: str
    robot_name: str
    link_names: tuple[str, ...]
    link_lines: tuple[int, ...]
    joints: tuple[UrdfJoint, ...]

    def child_joint(self) -> dict[str, UrdfJoint]:
        """The joint whose child each link is (a root link has none)."""
        return {j.child: j for j in self.joints}


class _Lines:
    """Elements with the (line, column) of their start tag."""

    def __init__(self) -> None:
        self.at: dict[int, tuple[int, int]] = {}

    def of(self, el: ET.Element) -> tuple[int, int]:
        return self.at.get(id(el), (0, 0))


def _read_xml(path: str) -> tuple[ET.Element, _Lines]:
    with open(path, "rb") as fh:
        data = fh.read()
    builder = ET.TreeBuilder()
    lines = _Lines()
    parser = xml.parsers.expat.ParserCreate()

    def start(tag: str, attrs: dict[str, str]) -> None:
        el = builder.start(tag, attrs)
        lines.at[id(el)] = (parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    def end(tag: str) -> None:
        builder.end(tag)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as exc:
        # The same position ElementTree's ParseError.position gives; columns 1-based here. Printed
        # file:line:column like the USD reader's parse errors; .path stays the file, .where the place.
        msg = xml.parsers.expat.ErrorString(exc.code) if exc.code is not None else str(exc)
        err = FileFormatError(f"{path}:{exc.lineno}:{exc.offset + 1}", "", f"not valid XML: {msg}")
        err.path, err.where = path, f"line {exc.lineno}, column {exc.offset + 1}"
        raise err from None
    return builder.close(), lines


def _where(lines: _Lines, el: ET.Element) -> str:
    line, col = lines.of(el)
    return f"line {line}, column {col}"


def _numbers(path: str, lines: _Lines, el: ET.Element, attr: str, default: tuple[float, ...]) -> FloatArray:
    text = el.get(attr)
    if text is None:
        return np.array(default, dtype=np.float64)
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != len(default) or not all(math.isfinite(v) for v in values):
        raise FileFormatError(
            path,
            _where(lines, el),
            f"<{el.tag} {attr}={text!r}>: expected "
            + ("a finite number" if len(default) == 1 else f"{len(default)} finite numbers"),
        )
    return np.array(values, dtype=np.float64)


def _number(path: str, lines: _Lines, el: ET.Element, attr: str, default: float) -> float:
    return float(_numbers(path, lines, el, attr, (default,))[0])


#: The attributes of each element of a ``<joint>`` that erik reads (URDF's joint
#: specification); another one there is a typo that would silently take a default.
_ATTRIBUTES = {
    "joint": ("name", "type"),
    "origin": ("xyz", "rpy"),
    "parent": ("link",),
    "child": ("link",),
    "axis": ("xyz",),
    "limit": ("lower", "upper", "effort", "velocity"),
    "mimic": ("joint", "multiplier", "offset"),
}


def _attribute_problems(lines: _Lines, el: ET.Element, name: str) -> list[tuple[str, str]]:
    """(place, message) for each attribute a URDF element of the joint does not take (a
    namespaced one, or ``xmlns``, is kept), and for a second ``<origin>``, ``<axis>``,
    ``<limit>``, ``<parent>``, ``<child>`` or ``<mimic>``. Refused for joints on the chain
    only (``erik.io.urdf.read_urdf``): a typo elsewhere does not change erik's chain."""
    out = []
    seen: set[str] = set()
    for sub in [el, *el]:
        known = _ATTRIBUTES.get(sub.tag)
        if known is None:
            continue
        if sub is not el:
            if sub.tag in seen:
                out.append((_where(lines, sub), f"joint {name!r} has a second <{sub.tag}>; URDF takes one"))
            seen.add(sub.tag)
        for attr in sub.keys():
            if attr in known or ":" in attr or attr.startswith("{") or attr == "xmlns":
                continue
            if sub.tag == "origin" and attr == "quat_xyzw":
                why = "URDF 1.1's <origin quat_xyzw> is not read by erik: write the rotation as rpy"
            else:
                why = f"<{sub.tag}> has no attribute {attr!r} (URDF's <{sub.tag}> takes {', '.join(known)})"
            out.append((_where(lines, sub), f"joint {name!r}: {why}"))
    return out


def _joint(path: str, lines: _Lines, el: ET.Element) -> UrdfJoint:
    where = _where(lines, el)
    name = el.get("name")
    if not name:
        raise FileFormatError(path, where, "<joint> without a name")
    problems = _attribute_problems(lines, el, name)
    jtype = el.get("type", "")
    if jtype not in _TYPES:
        raise FileFormatError(
            path, where, f"joint {name!r}: unknown type {jtype!r} (URDF joint types: {', '.join(_TYPES)})"
        )
    ends = {}
    for tag in ("parent", "child"):
        sub = el.find(tag)
        link = sub.get("link") if sub is not None else None
        if not link:
            raise FileFormatError(path, where, f"joint {name!r}: no <{tag} link=...>")
        ends[tag] = link
    origin = el.find("origin")
    rot = np.array([1.0, 0.0, 0.0, 0.0])
    trans = np.zeros(3)
    if origin is not None:
        trans = _numbers(path, lines, origin, "xyz", (0.0, 0.0, 0.0))
        rot = rpy_to_quat(_numbers(path, lines, origin, "rpy", (0.0, 0.0, 0.0)))
    axis = np.array([1.0, 0.0, 0.0])  # URDF's default axis
    axis_el = el.find("axis")
    if axis_el is not None and jtype != "fixed":
        axis = _numbers(path, lines, axis_el, "xyz", (1.0, 0.0, 0.0))
        length = float(np.linalg.norm(axis))
        if length < 1e-9:
            raise FileFormatError(path, _where(lines, axis_el), f"joint {name!r}: <axis xyz> is zero")
        axis = axis / length
    lower = upper = math.nan
    limit = el.find("limit")
    if limit is not None:
        if jtype == "revolute" and limit.get("lower") is None and limit.get("upper") is None:
            problems.append(
                (
                    _where(lines, limit),
                    f"revolute joint {name!r}: <limit> has neither lower= nor upper= [rad]; URDF's default 0 "
                    "for both would lock it (add them, or make the joint fixed or continuous)",
                )
            )
        # URDF: lower and upper default to 0 (urdfdom's reading of the specification).
        lower = _number(path, lines, limit, "lower", 0.0)
        upper = _number(path, lines, limit, "upper", 0.0)
    mimic = el.find("mimic")
    mimic_name = (mimic.get("joint") or "?") if mimic is not None else ""
    for a in (rot, trans, axis):
        a.flags.writeable = False
    return UrdfJoint(
        name,
        jtype,
        ends["parent"],
        ends["child"],
        rot,
        trans,
        axis,
        lower,
        upper,
        mimic_name,
        *lines.of(el),
        problems=tuple(problems),
    )


def parse_urdf(path: str | os.PathLike[str]) -> UrdfTree:
    """Read the links and joints of a URDF file (no chain chosen yet).

    Raises:
        FileFormatError: not XML (expat's line, column and message), not a ``<robot>``,
            an unexpanded xacro file, a joint without a name, type, parent or child,
            unknown links, a link with two parents, two links or joints of one name.
        OSError: the file cannot be opened.
    """
    p = os.fspath(path)
    root, lines = _read_xml(p)
    if root.tag != "robot":
        raise FileFormatError(p, _where(lines, root), f"not a URDF file: the root element is <{root.tag}>, not <robot>")
    for el in root.iter():
        if el.tag.startswith("xacro:"):
            raise FileFormatError(
                p,
                _where(lines, el),
                f"<{el.tag}>: this is a xacro file; expand it first (xacro {os.path.basename(p)} > robot.urdf)",
            )
    link_names: list[str] = []
    link_lines: list[int] = []
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise FileFormatError(p, _where(lines, el), "<link> without a name")
        if name in link_names:
            raise FileFormatError(p, _where(lines, el), f"link {name!r} is defined twice")
        link_names.append(name)
        link_lines.append(lines.of(el)[0])
    joints: list[UrdfJoint] = []
    children: dict[str, str] = {}
    known = set(link_names)
    for el in root.findall("joint"):
        j = _joint(p, lines, el)
        if any(j.name == o.name for o in joints):
            raise FileFormatError(p, _where(lines, el), f"joint {j.name!r} is defined twice")
        for end in (j.parent, j.child):
            if end not in known:
                raise FileFormatError(p, _where(lines, el), f"joint {j.name!r}: link {end!r} is not defined")
        if j.child in children:
            raise FileFormatError(
                p,
                _where(lines, el),
                f"joint {j.name!r}: link {j.child!r} is already the child of joint {children[j.child]!r}",
            )
        children[j.child] = j.name
        joints.append(j)
    if not link_names:
        raise FileFormatError(p, _where(lines, root), "the robot has no <link>")
    return UrdfTree(p, root.get("name", "robot"), tuple(link_names), tuple(link_lines), tuple(joints))
