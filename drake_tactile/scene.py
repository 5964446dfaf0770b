"""The scene: the unknown object (and its floor or table) in the plant.

The object comes from :mod:`drake_tactile.objects`, so the simulator and the
metrics share one ground truth: its watertight mesh is written next to a
generated SDFormat file and loaded as a rigid-hydroelastic body welded to the
world (a rigid-hydroelastic mesh keeps its concavities; a point-contact mesh
would collide as its convex hull).
"""

from __future__ import annotations

import dataclasses as dc
import tempfile
from pathlib import Path

import igl
import numpy as np

from drake_tactile.geometry import write_obj
from drake_tactile.objects import GroundTruthObject
from drake_tactile.robots.common import PROBE_FRICTION, make_parser

__all__ = [
    "DEFAULT_FRICTION",
    "DEFAULT_MASS",
    "FREE_JOINT",
    "FREE_START_FRAME",
    "FreeBody",
    "HULL_FILE",
    "HULL_MODULUS",
    "HULL_VERTICES",
    "SUPPORT_CONTACT",
    "add_free_object_joint",
    "add_scene",
    "decimated_mesh",
    "filter_free_object_contact",
    "free_body_inertia",
    "mesh_friction_for",
    "support_hull",
]

#: Coulomb friction of the object and its support unless the scenario
#: gives ``object.friction`` (static = dynamic).
DEFAULT_FRICTION = 0.3
#: A free object's mass when the scenario gives neither mass nor density [kg].
DEFAULT_MASS = 1.0
#: The hydroelastic modulus of a free object's convex hull, the geometry
#: that rests on the support [Pa]: stiff enough that a 3 kg object sinks
#: by microns.
HULL_MODULUS = 1.0e7


def mesh_friction_for(pair: float, probe: float = PROBE_FRICTION) -> float:
    """The object's own friction that Drake's rule, 2 a b / (a + b),
    combines with the probe's into ``pair`` (needs pair < 2 probe)."""
    if not 0 < pair < 2 * probe:
        raise ValueError(f"a pair friction of {pair} needs one below {2 * probe:g}")
    return probe * pair / (2 * probe - pair)


def _contact(friction: float, compliant: float | None = None) -> str:
    """The proximity properties: rigid hydroelastic, or compliant with the
    given modulus [Pa]."""
    kind = (
        "<drake:rigid_hydroelastic/>"
        if compliant is None
        else "<drake:compliant_hydroelastic/>\n          "
        f"<drake:hydroelastic_modulus>{compliant:g}</drake:hydroelastic_modulus>"
    )
    return f"""
        <drake:proximity_properties>
          {kind}
          <drake:mu_dynamic>{float(friction)!r}</drake:mu_dynamic>
          <drake:mu_static>{float(friction)!r}</drake:mu_static>
          <drake:hunt_crossley_dissipation>5.0</drake:hunt_crossley_dissipation>
        </drake:proximity_properties>"""


@dc.dataclass(frozen=True)
class FreeBody:
    """A free object's mass [kg], centre of mass in world at the start [m]
    and rotational inertia about it (3, 3) [kg m^2], of the solid shape at
    uniform density."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def free_body_inertia(
    V: np.ndarray, F: np.ndarray, *, mass: float | None, density: float | None
) -> FreeBody:
    """The solid, uniform-density inertia of the closed mesh ``(V, F)``
    (world coordinates) with the given mass, or density (Drake's
    ``CalcSpatialInertia`` over the surface mesh)."""
    from pydrake.geometry import SurfaceTriangle, TriangleSurfaceMesh
    from pydrake.multibody.tree import CalcSpatialInertia

    mesh = TriangleSurfaceMesh(
        [SurfaceTriangle(*map(int, f)) for f in F], np.asarray(V, dtype=float)
    )
    unit = CalcSpatialInertia(mesh, 1.0)  # its mass is the volume
    volume = unit.get_mass()
    if not volume > 0:
        raise ValueError(f"the object's mesh encloses no volume ({volume:g} m^3)")
    rho = density if density is not None else (mass or DEFAULT_MASS) / volume
    M = CalcSpatialInertia(mesh, float(rho))
    com = np.asarray(M.get_com())
    about_com = M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    return FreeBody(mass=float(M.get_mass()), com=com, inertia=about_com)


#: The vertices of a free object's support hull at most (see
#: :func:`support_hull`).
HULL_VERTICES = 64


def support_hull(V: np.ndarray, max_vertices: int = HULL_VERTICES):
    """A convex hull of the mesh's vertices ``V`` with at most
    ``max_vertices`` corners, for the geometry a free object rests on.

    The corners are the hull's own vertices, picked farthest-first from the
    lowest one, so the hull stays inside the true one and keeps its lowest
    points on the support; Drake's contact surface between the compliant
    hull and the support costs in proportion to the hull's faces, and the
    full hull of a 3360-triangle bowl made the bare plant 4.7x slower. Returns
    ``(vertices, faces)`` with outward faces.
    """
    from scipy.spatial import ConvexHull

    V = np.asarray(V, dtype=float)
    corners = V[ConvexHull(V).vertices]
    if len(corners) > max_vertices:
        picked = [int(np.argmin(corners[:, 2]))]
        gap = np.linalg.norm(corners - corners[picked[0]], axis=1)
        while len(picked) < max_vertices:
            picked.append(int(np.argmax(gap)))
            gap = np.minimum(gap, np.linalg.norm(corners - corners[picked[-1]], axis=1))
        corners = corners[picked]
    hull = ConvexHull(corners)
    faces = hull.simplices.copy()
    centre = corners.mean(axis=0)
    for f in faces:  # outward: the normal points away from the centre
        a, b, c = corners[f]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:
            f[[1, 2]] = f[[2, 1]]
    return corners, faces


def _inertial_sdf(body: FreeBody) -> str:
    """The inertial element about the link's origin, the centre of mass."""
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = body.inertia.tolist()
    return f"""
      <inertial>
        <mass>{float(body.mass)!r}</mass>
        <inertia><ixx>{ixx!r}</ixx><ixy>{ixy!r}</ixy><ixz>{ixz!r}</ixz>
          <iyy>{iyy!r}</iyy><iyz>{iyz!r}</iyz><izz>{izz!r}</izz></inertia>
      </inertial>"""


def _object_sdf(
    mesh_file: str,
    rgba: str,
    contact_file: str | None = None,
    *,
    friction: float = DEFAULT_FRICTION,
    mesh_friction: float | None = None,
    free_body: FreeBody | None = None,
) -> str:
    """The object's model: welded at the world's origin (its mesh is in
    world coordinates), or a free link whose frame is at the centre of mass
    (the geometry offset back), with the support hull beside the mesh."""
    if free_body is None:
        link_pose = geometry_pose = inertial = hull = ""
        weld = (
            '<joint name="weld" type="fixed"><parent>world</parent>'
            "<child>object</child></joint>"
        )
    else:
        x, y, z = free_body.com.tolist()
        link_pose = f"\n      <pose>{x!r} {y!r} {z!r} 0 0 0</pose>"
        geometry_pose = f"\n        <pose>{-x!r} {-y!r} {-z!r} 0 0 0</pose>"
        inertial = _inertial_sdf(free_body)
        weld = ""
        hull = f"""
      <collision name="{SUPPORT_CONTACT}">{geometry_pose}
        <geometry><mesh><uri>{HULL_FILE}</uri><drake:declare_convex/></mesh></geometry>
        {_contact(friction, HULL_MODULUS)}
      </collision>"""
    return f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="object">
    <link name="object">{link_pose}{inertial}
      <visual name="visual">{geometry_pose}
        <geometry><mesh><uri>{mesh_file}</uri></mesh></geometry>
        <material><diffuse>{rgba}</diffuse></material>
      </visual>
      <collision name="collision">{geometry_pose}
        <geometry><mesh><uri>{contact_file or mesh_file}</uri></mesh></geometry>
        {_contact(friction if mesh_friction is None else mesh_friction)}
      </collision>{hull}
    </link>
    {weld}
  </model>
</sdf>
"""


def _support_sdf(
    height: float,
    centre_xy,
    half_extent: float,
    *,
    friction: float = DEFAULT_FRICTION,
) -> str:
    thickness = 0.05
    x, y = centre_xy
    size = f"{2 * half_extent} {2 * half_extent} {thickness}"
    contact = _contact(friction)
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
        <geometry><box><size>{size}</size></box></geometry>{contact}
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
    friction: float | None = None,
    probe_friction: float | None = None,
    free_body: FreeBody | None = None,
):
    """Adds the object (and a support plane if it stands on one) to the plant.

    ``contact_triangles`` (the scenario's ``plant.object_contact_triangles``)
    gives the object a decimated mesh for contact while its visual keeps the
    full one. ``friction`` is the object's and its support's Coulomb
    friction (default :data:`DEFAULT_FRICTION`); ``probe_friction``, the
    pair's coefficient against the probe, sets the object mesh's own (which
    touches nothing else) so that Drake's combination with the probe's
    gives it (:func:`mesh_friction_for`). With ``free_body``
    (:func:`free_body_inertia`) the object is not welded: it gets that
    inertia, and a second collision geometry, its convex hull, compliant
    (:data:`HULL_MODULUS`), rests on the support: a rigid mesh on the rigid
    support would fall back to point contact, one point per pair
    (docs/decisions.md, "Resting objects and the push"). The caller adds the
    floating joint once the robot is in (:func:`add_free_object_joint`) and
    filters the pairs (:func:`filter_free_object_contact`). Returns the
    directory the generated files were written to.
    """
    friction = DEFAULT_FRICTION if friction is None else float(friction)
    directory = Path(directory or tempfile.mkdtemp(prefix="drake_tactile_scene_"))
    directory.mkdir(parents=True, exist_ok=True)
    mesh_path = obj.write_mesh(directory / "object.obj")
    contact_file = None
    if contact_triangles is not None:
        V, F = decimated_mesh(*obj.triangle_mesh(), contact_triangles)
        contact_file = "object_contact.obj"
        write_obj(directory / contact_file, V, F, header="drake-tactile contact mesh")
    if free_body is not None:
        V, F = support_hull(obj.triangle_mesh()[0])
        write_obj(directory / HULL_FILE, V, F, header="drake-tactile support hull")
    sdf_path = directory / "object.sdf"
    sdf_path.write_text(
        _object_sdf(
            Path(mesh_path).name,
            "0.75 0.75 0.8 1",
            contact_file,
            friction=friction,
            mesh_friction=None
            if probe_friction is None
            else mesh_friction_for(probe_friction),
            free_body=free_body,
        )
    )
    parser = make_parser(plant)
    parser.AddModels(str(sdf_path))
    if obj.support_height is not None:
        lower, upper = obj.bounds
        centre = 0.5 * (lower[:2] + upper[:2])
        half = 0.5 * float(max(upper[:2] - lower[:2])) + 0.25
        support = directory / "support.sdf"
        support.write_text(
            _support_sdf(
                float(obj.support_height),
                centre,
                half,
                friction=friction,
            )
        )
        parser.AddModels(str(support))
    return directory


#: The file of a free object's support hull, beside ``object.obj``.
HULL_FILE = "object_support_hull.obj"
#: The name of a free object's floating joint, and of the world frame at
#: its starting centre of mass the joint hangs from.
FREE_JOINT = "object_free"
FREE_START_FRAME = "object_start"
#: The name of a free object's collision geometry that rests on the support.
SUPPORT_CONTACT = "support_contact"


def add_free_object_joint(plant, free_body: FreeBody):
    """Gives the free object its floating joint (roll-pitch-yaw, so that the
    plant keeps as many positions as velocities) from a world frame at its
    starting centre of mass, added after the robot so that its six
    coordinates come last in the plant's state: the robot's own come first,
    as they do with a welded object. At zero the object is where the
    scenario put it, and the coordinates are its centre of mass's
    displacement [m] and its roll, pitch and yaw [rad]."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import FixedOffsetFrame, RpyFloatingJoint

    start = plant.AddFrame(
        FixedOffsetFrame(
            FREE_START_FRAME, plant.world_frame(), RigidTransform(free_body.com)
        )
    )
    body = plant.GetBodyByName("object")
    return plant.AddJoint(RpyFloatingJoint(FREE_JOINT, start, body.body_frame()))


def filter_free_object_contact(plant, scene_graph) -> None:
    """After ``Finalize``: the free object's hull touches only the support,
    and its mesh everything but the support (the probe feels the true
    shape, the support carries the hull)."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    inspector = scene_graph.model_inspector()
    body = plant.GetBodyByName("object")
    hull, mesh = [], []
    for g in plant.GetCollisionGeometriesForBody(body):
        (hull if inspector.GetName(g).endswith(SUPPORT_CONTACT) else mesh).append(g)
    support = list(plant.GetCollisionGeometriesForBody(plant.GetBodyByName("support")))
    others = [
        g
        for g in inspector.GetAllGeometryIds()
        if inspector.GetProximityProperties(g) is not None
        and g not in hull + mesh + support
    ]
    manager = scene_graph.collision_filter_manager()
    manager.Apply(
        CollisionFilterDeclaration()
        .ExcludeBetween(GeometrySet(hull), GeometrySet(others))
        .ExcludeBetween(GeometrySet(mesh), GeometrySet(support))
    )
