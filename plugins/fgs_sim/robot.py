"""The arm as PyBullet sees it: the robot's URDF with a suction cup link fixed on the tool frame.

The cup is a real link of the arm (a rigid child of ``tool_frame``), a rod plus a cup whose tip
is the tool centre point ``tcp_offset``. Mesh paths of the original URDF are made absolute so
the augmented copy can live in a temporary directory.
"""

from __future__ import annotations

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from typing import Sequence

import numpy as np

from fgs_core.errors import ConfigError

__all__ = ["SUCTION_LINK", "augment_urdf"]

SUCTION_LINK = "fgs_suction_cup"


def _rpy_aligning_z(v: np.ndarray) -> tuple[float, float, float]:
    """URDF rpy (fixed-axis xyz) of a rotation taking +z onto the unit vector ``v``."""
    from scipy.spatial.transform import Rotation

    v = v / np.linalg.norm(v)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, v)
    s, c = np.linalg.norm(axis), float(np.dot(z, v))
    if s < 1e-12:
        R = Rotation.identity() if c > 0 else Rotation.from_euler("x", math.pi)
    else:
        R = Rotation.from_rotvec(axis / s * math.atan2(s, c))
    return tuple(float(a) for a in R.as_euler("xyz"))  # type: ignore[return-value]


def _resolve_mesh(fn: str, base_dir: str) -> str | None:
    """An absolute path for a URDF mesh reference, searched the way PyBullet does (relative to
    the URDF; ``package://`` stripped, with or without its package name); None if not found."""
    if not fn:
        return None
    if fn.startswith("file://"):
        fn = fn[len("file://"):]
    if os.path.isabs(fn):
        return fn
    rest = fn[len("package://"):] if fn.startswith("package://") else fn
    tries = [os.path.join(base_dir, rest), os.path.join(os.path.dirname(base_dir), rest)]
    if "/" in rest:
        tries.append(os.path.join(base_dir, rest.split("/", 1)[1]))
    for t in tries:
        if os.path.isfile(t):
            return os.path.normpath(t)
    return None


def _declare_prefixes(text: str) -> str:
    """Declare namespace prefixes a URDF uses without declaring them (e.g. ``drake:``), so
    that an XML parser accepts it; the attributes keep their meaning for PyBullet (ignored)."""
    import re

    used = set(re.findall(r"[\s<]([A-Za-z_][\w.-]*):[A-Za-z_][\w.-]*\s*=", text))
    declared = set(re.findall(r"xmlns:([A-Za-z_][\w.-]*)\s*=", text))
    missing = sorted(used - declared - {"xmlns", "xml"})
    if not missing:
        return text
    decl = " ".join(f'xmlns:{p}="urn:fgs-sim:undeclared:{p}"' for p in missing)
    return re.sub(r"<robot\b", f"<robot {decl}", text, count=1)


def augment_urdf(
    urdf_path: str,
    tool_frame: str,
    tcp_offset: Sequence[float],
    cup_radius: float,
    out_dir: str | None = None,
    visual_from_collision: bool = False,
) -> str:
    """Write a copy of ``urdf_path`` with a suction cup link on ``tool_frame``; return its path.

    With ``visual_from_collision`` every link is drawn with its collision geometry (far fewer
    triangles than detailed visual meshes, so rendering and loading are faster).

    Raises ``ConfigError`` when the file is not a URDF or has no link ``tool_frame``.
    """
    try:
        with open(urdf_path, encoding="utf-8") as f:
            text = f.read()
        root = ET.fromstring(_declare_prefixes(text))
    except (ET.ParseError, OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"robot.urdf {urdf_path!r} could not be read as a URDF: {exc}") from None
    tree = ET.ElementTree(root)
    if root.tag != "robot":
        raise ConfigError(f"robot.urdf {urdf_path!r} is not a URDF (root element <{root.tag}>, expected <robot>)")
    links = [l.get("name") for l in root.findall("link")]
    if tool_frame not in links:
        raise ConfigError(f"robot.tool_frame={tool_frame!r} is not a link of {urdf_path!r}; links: {', '.join(map(str, links))}")
    base_dir = os.path.dirname(os.path.abspath(urdf_path))
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        resolved = _resolve_mesh(fn, base_dir)
        if resolved is not None:
            mesh.set("filename", resolved)
    if visual_from_collision:
        for link_el in root.findall("link"):
            cols = link_el.findall("collision")
            if not cols:
                continue
            for v in link_el.findall("visual"):
                link_el.remove(v)
            for k, c in enumerate(cols):
                v = ET.SubElement(link_el, "visual")
                for child in c:
                    v.append(child)
                m = ET.SubElement(v, "material", name=f"fgs_robot_grey_{link_el.get('name')}_{k}")
                ET.SubElement(m, "color", rgba="0.78 0.79 0.8 1")
            # (ElementTree shares the children between collision and visual: write copies)
            for v in link_el.findall("visual"):
                for child in list(v):
                    v.remove(child)
                    v.append(ET.fromstring(ET.tostring(child)))
    off = np.asarray(tcp_offset, float)
    L = float(np.linalg.norm(off))
    if L < 0.02:
        raise ConfigError(f"robot.tcp_offset={list(tcp_offset)} is too short for a suction cup (needs >= 0.02 m)")
    rpy = _rpy_aligning_z(off)
    cup_len = 0.02
    rod_len = L - cup_len
    link = ET.SubElement(root, "link", name=SUCTION_LINK)

    def _cyl(parent: ET.Element, tag: str, z0: float, length: float, radius: float, rgba: str | None = None) -> None:
        el = ET.SubElement(parent, tag)
        ET.SubElement(el, "origin", xyz=f"0 0 {z0 + length / 2:.6f}", rpy="0 0 0")
        g = ET.SubElement(el, "geometry")
        ET.SubElement(g, "cylinder", radius=f"{radius:.6f}", length=f"{length:.6f}")
        if rgba is not None:
            m = ET.SubElement(el, "material", name=f"{SUCTION_LINK}_{tag}_{z0:.3f}")
            ET.SubElement(m, "color", rgba=rgba)

    _cyl(link, "visual", 0.0, rod_len, 0.6 * cup_radius, "0.75 0.75 0.78 1")
    _cyl(link, "visual", rod_len, cup_len, cup_radius, "0.12 0.12 0.12 1")
    _cyl(link, "collision", 0.0, rod_len, 0.6 * cup_radius)
    _cyl(link, "collision", rod_len, cup_len, cup_radius)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value="0.15")
    ET.SubElement(inertial, "inertia", ixx="1e-4", ixy="0", ixz="0", iyy="1e-4", iyz="0", izz="1e-4")
    joint = ET.SubElement(root, "joint", name=f"{SUCTION_LINK}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=tool_frame)
    ET.SubElement(joint, "child", link=SUCTION_LINK)
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy=f"{rpy[0]:.9f} {rpy[1]:.9f} {rpy[2]:.9f}")
    out_dir = out_dir or tempfile.mkdtemp(prefix="fgs_sim_")
    out = os.path.join(out_dir, "robot_with_suction.urdf")
    tree.write(out, encoding="utf-8", xml_declaration=True)
    return out
