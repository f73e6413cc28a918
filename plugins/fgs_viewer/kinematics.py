"""Forward kinematics of a serial URDF chain in numpy, to draw a planned arm motion.

Only what a viewer needs: the world positions of the joint frames along the chain from the
URDF's root to ``tool_frame``, and the tool centre point, for given joint angles (rad).
Joint origins use the URDF's fixed-axis roll-pitch-yaw; revolute/continuous joints turn
about ``axis``, prismatic ones slide along it.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.geometry.points import urdf_origin

__all__ = ["Chain", "load_chain"]


def _origin(el: ET.Element | None) -> np.ndarray:
    return np.eye(4) if el is None else urdf_origin(el.get("xyz"), el.get("rpy"))


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    origin: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class Chain:
    """The joints from the root link to the tool frame, the base pose and the TCP offset."""

    joints: tuple[_Joint, ...]
    T_world_base: np.ndarray
    tcp_offset: np.ndarray

    def frames(self, q: Mapping[str, float]) -> np.ndarray:
        """(J+2, 3) world positions: the base, each joint frame along the chain, the TCP."""
        T = self.T_world_base.copy()
        pts = [T[:3, 3].copy()]
        for j in self.joints:
            T = T @ j.origin
            a = float(q.get(j.name, 0.0))
            if j.kind in ("revolute", "continuous"):
                M = np.eye(4)
                M[:3, :3] = Rotation.from_rotvec(j.axis * a).as_matrix()
                T = T @ M
            elif j.kind == "prismatic":
                M = np.eye(4)
                M[:3, 3] = j.axis * a
                T = T @ M
            pts.append(T[:3, 3].copy())
        pts.append((T @ np.append(self.tcp_offset, 1.0))[:3])
        return np.asarray(pts)

    def tcp(self, q: Mapping[str, float]) -> np.ndarray:
        return self.frames(q)[-1]

    def path(self, names: Sequence[str], positions: np.ndarray) -> np.ndarray:
        """(T, J+2, 3) frames for each row of ``positions`` over joints ``names``."""
        return np.stack([self.frames(dict(zip(names, row))) for row in np.asarray(positions, dtype=float)])


def load_chain(urdf_path: str, tool_frame: str, tcp_offset: Sequence[float] = (0, 0, 0),
               base_xyz: Sequence[float] = (0, 0, 0), base_rpy: Sequence[float] = (0, 0, 0)) -> Chain:
    """The chain of ``urdf_path`` ending at link ``tool_frame``; ValueError naming the links
    when it is not there."""
    with open(urdf_path) as fh:
        text = re.sub(r"\s[A-Za-z_][\w.-]*:[\w.-]+=\"[^\"]*\"", "", fh.read())
    root = ET.fromstring(text)
    by_child = {}
    for j in root.findall("joint"):
        child = j.find("child")
        if child is not None:
            by_child[child.get("link")] = j
    links = [l.get("name") for l in root.findall("link")]
    if tool_frame not in links:
        raise ValueError(f"{urdf_path}: no link {tool_frame!r}; links are {links}")
    chain = []
    link = tool_frame
    while link in by_child:
        j = by_child[link]
        axis_el = j.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
        n = np.linalg.norm(axis)
        chain.append(_Joint(j.get("name"), j.get("type", "fixed"), _origin(j.find("origin")), axis / n if n > 0 else axis))
        link = j.find("parent").get("link")
    base = np.eye(4)
    base[:3, :3] = Rotation.from_euler("xyz", list(base_rpy)).as_matrix()
    base[:3, 3] = list(base_xyz)
    return Chain(tuple(reversed(chain)), base, np.asarray(tcp_offset, dtype=float))
