"""Meshcat drawing of the learned surface, the path and the control vectors."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.perception import BaseField, Fields, PointCloud
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_tactile.surface import SurfaceMesh

PREFIX = "/drake_tactile"
ARROW_LENGTH = 0.08
# (name, colour): the paper's Fig. 3b colours.
ARROWS = (
    ("normal", Rgba(0.9, 0.1, 0.1, 1.0)),
    ("variance_gradient", Rgba(0.05, 0.05, 0.05, 1.0)),
    ("projected_gradient", Rgba(0.1, 0.8, 0.8, 1.0)),
    ("direction", Rgba(0.1, 0.75, 0.1, 1.0)),
)


def variance_colors(variance: np.ndarray, prior_variance: float) -> np.ndarray:
    """(3, V) RGB colours: red for high variance, blue for low (paper's figures)."""
    t = np.clip(np.asarray(variance, float) / prior_variance, 0.0, 1.0) ** 0.5
    return np.vstack([t, 0.15 * np.ones_like(t), 1.0 - t])


def _arrow_pose(origin, direction) -> RigidTransform:
    """Pose of a z-axis arrow from ``origin`` along ``direction``."""
    d = np.asarray(direction, float)
    norm = np.linalg.norm(d)
    z = d / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), origin)


class SurfaceVisualizer(LeafSystem):
    """Draws the exploration in Meshcat, live and into the recording.

    - the learned surface coloured by variance (red high, blue low), one
      Meshcat object per extraction, shown only from its extraction time on;
    - the travelled path of the tip and the tactile points (on-surface dark,
      free-space light), drawn in chunks that appear over time;
    - arrows at the contact point for the GP normal (red), the variance
      gradient (black), its tangent projection (turquoise) and the
      exploration direction (green), as in the paper's Fig. 3b.

    Meshcat recordings animate only transforms and properties, so every
    object is created once and toggled with ``visible`` at recording times.

    .. pydrake_system::

        name: SurfaceVisualizer
        input_ports:
        - surface_mesh
        - surface_version
        - gp_model
        - tip_position
        - contact_point
        - surface_normal
        - direction
        output_ports: []
    """

    def __init__(self, *, meshcat, period: float = 0.1, chunk: int = 20):
        super().__init__()
        self._meshcat = meshcat
        self._chunk = chunk
        self._surface_mesh = self.DeclareAbstractInputPort(
            "surface_mesh", AbstractValue.Make(SurfaceMesh.empty())
        )
        self._surface_version = self.DeclareVectorInputPort("surface_version", 1)
        self._gp_model = self.DeclareAbstractInputPort(
            "gp_model", AbstractValue.Make(object())
        )
        self._tip_position = self.DeclareVectorInputPort("tip_position", 3)
        self._contact_point = self.DeclareVectorInputPort("contact_point", 3)
        self._surface_normal = self.DeclareVectorInputPort("surface_normal", 3)
        self._direction = self.DeclareVectorInputPort("direction", 3)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._initialize)
        self._reset()

    def _reset(self):
        self._last_version = 0
        self._surface_count = 0
        self._path: list[np.ndarray] = []
        self._path_chunks = 0
        self._points_drawn = 0
        self._point_chunks = 0

    def _show_from(self, path: str, t: float, previous: str | None = None):
        m = self._meshcat
        m.SetProperty(path, "visible", False, time_in_recording=0.0)
        m.SetProperty(path, "visible", True, time_in_recording=t)
        m.SetProperty(path, "visible", True)
        if previous is not None:
            m.SetProperty(previous, "visible", False, time_in_recording=t)
            m.SetProperty(previous, "visible", False)

    def _initialize(self, context):
        self._reset()
        m = self._meshcat
        m.Delete(PREFIX)
        for name, rgba in ARROWS:
            path = f"{PREFIX}/arrows/{name}"
            m.SetObject(f"{path}/shaft", Cylinder(0.003, ARROW_LENGTH), rgba)
            m.SetTransform(
                f"{path}/shaft", RigidTransform([0.0, 0.0, ARROW_LENGTH / 2])
            )
            m.SetObject(f"{path}/head", Sphere(0.007), rgba)
            m.SetTransform(f"{path}/head", RigidTransform([0.0, 0.0, ARROW_LENGTH]))
        return EventStatus.Succeeded()

    def _publish(self, context):
        t = context.get_time()
        self._draw_surface(context, t)
        self._draw_path(context, t)
        self._draw_points(context, t)
        self._draw_arrows(context, t)
        return EventStatus.Succeeded()

    def _draw_surface(self, context, t):
        version = int(self._surface_version.Eval(context)[0])
        if version == self._last_version:
            return
        self._last_version = version
        mesh = self._surface_mesh.Eval(context)
        if mesh.is_empty:
            return
        gp = self._gp_model.Eval(context)
        prior = 1.0 / gp.length_scale
        variance = (
            mesh.variance if mesh.variance is not None else np.zeros(len(mesh.vertices))
        )
        path = f"{PREFIX}/surface/{self._surface_count:04d}"
        previous = (
            f"{PREFIX}/surface/{self._surface_count - 1:04d}"
            if self._surface_count
            else None
        )
        self._meshcat.SetTriangleColorMesh(
            path,
            np.asfortranarray(mesh.vertices.T, dtype=float),
            np.asfortranarray(mesh.faces.T, dtype=np.int32),
            np.asfortranarray(variance_colors(variance, prior)),
        )
        self._show_from(path, t, previous)
        self._surface_count += 1

    def _draw_path(self, context, t):
        self._path.append(np.array(self._tip_position.Eval(context)))
        start = self._path_chunks * self._chunk
        if len(self._path) - start <= self._chunk:
            return
        vertices = np.array(self._path[start : start + self._chunk + 1]).T
        path = f"{PREFIX}/path/{self._path_chunks:05d}"
        self._meshcat.SetLine(
            path, np.asfortranarray(vertices), 2.0, Rgba(0.1, 0.6, 0.1, 1.0)
        )
        self._show_from(path, t)
        self._path_chunks += 1

    def _draw_points(self, context, t):
        gp = self._gp_model.Eval(context)
        n = gp.num_points
        if n - self._points_drawn < self._chunk:
            return
        points = np.asarray(gp.points)[self._points_drawn : n]
        values = np.asarray(gp.values)[self._points_drawn : n]
        cloud = PointCloud(len(points), Fields(BaseField.kXYZs | BaseField.kRGBs))
        cloud.mutable_xyzs()[:] = points.T
        rgb = np.where(values[None, :] < 0.5, 20, 200).astype(np.uint8)
        cloud.mutable_rgbs()[:] = np.repeat(rgb, 3, axis=0)
        path = f"{PREFIX}/points/{self._point_chunks:05d}"
        self._meshcat.SetObject(path, cloud, point_size=0.008)
        self._show_from(path, t)
        self._points_drawn = n
        self._point_chunks += 1

    def _draw_arrows(self, context, t):
        gp = self._gp_model.Eval(context)
        x = np.array(self._contact_point.Eval(context))
        n = np.array(self._surface_normal.Eval(context))
        d = np.array(self._direction.Eval(context))
        if gp.num_points > 0:
            g = gp.variance_gradient(x)[0]
        else:
            g = np.zeros(3)
        projected = g - (g @ n) * n
        for (name, _), vector in zip(ARROWS, (n, g, projected, d), strict=True):
            path = f"{PREFIX}/arrows/{name}"
            visible = bool(np.linalg.norm(vector) > 1e-9)
            self._meshcat.SetTransform(
                path, _arrow_pose(x, vector), time_in_recording=t
            )
            self._meshcat.SetProperty(path, "visible", visible, time_in_recording=t)


def add_visualization(builder, scene_graph, meshcat, scenario, spec) -> None:
    """Adds Drake's MeshcatVisualizer and the SurfaceVisualizer to a builder.

    Only Meshcat is used: no LCM publishers (which would send UDP multicast).
    """
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
    from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

    MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(publish_period=1 / 32, prefix="illustration"),
    )
    ContactVisualizer.AddToBuilder(
        builder,
        builder.GetSubsystemByName("plant"),
        meshcat,
        ContactVisualizerParams(publish_period=1 / 32, newtons_per_meter=100.0),
    )
    visualizer = builder.AddNamedSystem(
        "surface_visualizer", SurfaceVisualizer(meshcat=meshcat)
    )
    estimator = builder.GetSubsystemByName("gp_estimator")
    sensor = builder.GetSubsystemByName("tactile_sensor")
    controller = builder.GetSubsystemByName("task_space_controller")
    strategy = builder.GetSubsystemByName("strategy")
    builder.Connect(
        estimator.GetOutputPort("surface_mesh"), visualizer.GetInputPort("surface_mesh")
    )
    for name in ("gp_model", "surface_version"):
        builder.Connect(estimator.GetOutputPort(name), visualizer.GetInputPort(name))
    for name in ("tip_position", "contact_point"):
        builder.Connect(sensor.GetOutputPort(name), visualizer.GetInputPort(name))
    builder.Connect(
        controller.GetOutputPort("surface_normal"),
        visualizer.GetInputPort("surface_normal"),
    )
    builder.Connect(
        strategy.GetOutputPort("direction"), visualizer.GetInputPort("direction")
    )
