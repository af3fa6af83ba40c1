"""Recorded edits (shared/scenarios/*.json, described in their README.md) as the client takes
them, for scripts that replay one: the mesh's path resolved, groups as (name, role, ids), and
every frame's targets as Affine matrices."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from .targets import Affine, affine

__all__ = ["Scenario", "load_scenario"]


@dataclass
class Scenario:
    """A scenario file's content. `mesh` is an absolute path; `groups` are (name, "fixed" |
    "handle", ids) as Client takes them; `frames` map each moving group to its Affine target;
    `controls` is the file's "controls" object (a cage or lattice) or None."""

    name: str
    mesh: str
    groups: List[Tuple[str, str, Sequence[int]]]
    frames: List[Dict[str, Affine]]
    vertices: int = 0
    controls: Optional[dict] = field(default=None, repr=False)

    def final_targets(self) -> Dict[str, Affine]:
        """Every moving group at its newest target over all frames (what the last frame shows)."""
        targets = {}
        for frame in self.frames:
            targets.update(frame)
        return targets


def load_scenario(path: str) -> Scenario:
    """Reads a scenario JSON file. Its mesh path is relative to the folder holding scenarios/
    (the file's grandparent) unless absolute."""
    with open(path) as f:
        sc = json.load(f)
    mesh = sc["mesh"]
    if not os.path.isabs(mesh):
        mesh = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(path))), mesh)
    groups = [(g["name"], "fixed" if g["motion"] == "fixed" else "handle", g["vertices"])
              for g in sc["groups"]]
    frames = [{name: affine(m) for name, m in frame.items()} for frame in sc["frames"]]
    return Scenario(name=sc.get("name", os.path.basename(path)), mesh=mesh, groups=groups,
                    frames=frames, vertices=sc.get("vertices", 0), controls=sc.get("controls"))
