"""The scene: the unknown object (and its floor or table) in the plant.

The object comes from :mod:`drake_tactile.objects`, so the simulator and the
metrics share one ground truth: its watertight mesh is written next to a
generated SDFormat file and loaded as a rigid-hydroelastic body welded to the
world (a rigid-hydroelastic mesh keeps its concavities; a point-contact mesh
would collide as its convex hull).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import igl
import numpy as np

from drake_tactile.geometry import write_obj
from drake_tactile.objects import GroundTruthObject
from drake_tactile.robots.common import make_parser

__all__ = [
    "add_scene",
    "decimated_mesh",
]

_CONTACT = """
        <drake:proximity_properties>
          <drake:rigid_hydroelastic/>
          <drake:mu_dynamic>0.3</drake:mu_dynamic>
          <drake:mu_static>0.3</drake:mu_static>
          <drake:hunt_crossley_dissipation>5.0</drake:hunt_crossley_dissipation>
        </drake:proximity_properties>"""


def _object_sdf(mesh_file: str, rgba: str, contact_file: str | None = None) -> str:
    return f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="object">
    <link name="object">
      <visual name="visual">
        <geometry><mesh><uri>{mesh_file}</uri></mesh></geometry>
        <material><diffuse>{rgba}</diffuse></material>
      </visual>
      <collision name="collision">
        <geometry><mesh><uri>{contact_file or mesh_file}</uri></mesh></geometry>
        {_CONTACT}
      </collision>
    </link>
    <joint name="weld" type="fixed"><parent>world</parent><child>object</child></joint>
  </model>
</sdf>
"""


def _support_sdf(height: float, centre_xy, half_extent: float) -> str:
    thickness = 0.05
    x, y = centre_xy
    size = f"{2 * half_extent} {2 * half_extent} {thickness}"
    return f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="support">
    <link name="support">
      <pose>{x} {y} {height - thickness / 2} 0 0 0</pose>
      <visual name="visual">
        <geometry><box><size>{size}</size></box></geometry>
        <material><diffuse>0.55 0.42 0.3 1</diffuse></material>
      </visual>
      <collision name="collision">
        <geometry><box><size>{size}</size></box></geometry>{_CONTACT}
      </collision>
    </link>
    <joint name="weld" type="fixed"><parent>world</parent><child>support</child></joint>
  </model>
</sdf>
"""


def decimated_mesh(V: np.ndarray, F: np.ndarray, max_triangles: int):
    """``(V, F)`` reduced to at most ``max_triangles`` triangles by libigl's
    quadric-error edge collapse (``igl.qslim``; a closed mesh stays
    closed); returned unchanged when it has no more than that already."""
    if len(F) <= max_triangles:
        return V, F
    U, G, _, _ = igl.qslim(
        np.asfortranarray(V, dtype=float),
        np.asfortranarray(F, dtype=np.int32),
        int(max_triangles),
    )
    if len(G) == 0:
        raise ValueError(
            f"plant.object_contact_triangles {max_triangles}: libigl could not "
            f"decimate the object's {len(F)}-triangle mesh"
        )
    return U, G


def add_scene(
    plant,
    obj: GroundTruthObject,
    directory: str | Path | None = None,
    *,
    contact_triangles: int | None = None,
):
    """Adds the object (and a support plane if it stands on one) to the plant.

    ``contact_triangles`` (the scenario's ``plant.object_contact_triangles``)
    gives the object a decimated mesh for contact while its visual keeps the
    full one. Returns the directory the generated files were written to.
    """
    directory = Path(directory or tempfile.mkdtemp(prefix="drake_tactile_scene_"))
    directory.mkdir(parents=True, exist_ok=True)
    mesh_path = obj.write_mesh(directory / "object.obj")
    contact_file = None
    if contact_triangles is not None:
        V, F = decimated_mesh(*obj.triangle_mesh(), contact_triangles)
        contact_file = "object_contact.obj"
        write_obj(directory / contact_file, V, F, header="drake-tactile contact mesh")
    sdf_path = directory / "object.sdf"
    sdf_path.write_text(
        _object_sdf(Path(mesh_path).name, "0.75 0.75 0.8 1", contact_file)
    )
    parser = make_parser(plant)
    parser.AddModels(str(sdf_path))
    if obj.support_height is not None:
        lower, upper = obj.bounds
        centre = 0.5 * (lower[:2] + upper[:2])
        half = 0.5 * float(max(upper[:2] - lower[:2])) + 0.25
        support = directory / "support.sdf"
        support.write_text(_support_sdf(float(obj.support_height), centre, half))
        parser.AddModels(str(support))
    return directory
