"""Meshcat drawing of the learned surface, the path and the control vectors,
the variance legend, and the camera framing."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, Mesh, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.perception import BaseField, Fields, PointCloud
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_tactile.scenario import scenario_object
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

__all__ = [
    "SurfaceVisualizer",
    "add_visualization",
    "camera_pose",
    "draw_variance_legend",
    "show_unlearned",
    "variance_colors",
]


def variance_colors(variance: np.ndarray, prior_variance: float) -> np.ndarray:
    """(3, V) RGB colours: red for high variance, blue for low (paper's figures)."""
    t = np.clip(np.asarray(variance, float) / prior_variance, 0.0, 1.0) ** 0.5
    return np.vstack([t, 0.15 * np.ones_like(t), 1.0 - t])


# The variance legend's scene-tree folder and its live read-out (a slider in
# Meshcat's controls panel: controls are not in the recording).
LEGEND = "/legend"
LEGEND_SLIDER = "variance max"
# Rows of the colour bar (its colours follow variance_colors along it).
LEGEND_ROWS = 32
# The default camera: from the front right above the workspace, this far
# from its centre per metre of the workspace's largest extent.
DEFAULT_CAMERA_OFFSET = (0.55, -0.8, 0.55)


def camera_pose(scenario) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, target) in world: the scenario's ``viewer``, or from
    the front right above the workspace, looking at its centre. ``run``
    sets Meshcat's camera with it, and the legend stands to its right."""
    lower = np.asarray(scenario.gp.workspace_lower, dtype=float)
    upper = np.asarray(scenario.gp.workspace_upper, dtype=float)
    centre, size = 0.5 * (lower + upper), float(np.max(upper - lower))
    viewer = scenario.viewer
    target = centre if viewer.camera_target is None else viewer.camera_target
    position = (
        centre + size * np.array(DEFAULT_CAMERA_OFFSET)
        if viewer.camera_position is None
        else viewer.camera_position
    )
    return np.asarray(position, dtype=float), np.asarray(target, dtype=float)


@dataclass(frozen=True)
class LegendFrame:
    """Where the legend stands: its bar's lower left corner, the directions
    of its width (``right``, horizontal, to the camera's right) and height
    (``up``, world z), and its height [m]. It faces the camera."""

    origin: np.ndarray
    right: np.ndarray
    up: np.ndarray
    height: float

    def point(self, u, v) -> np.ndarray:
        """(k, 3) points at ``u`` [m] along ``right`` and ``v`` along ``up``."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        return self.origin + u.reshape(-1, 1) * self.right + v.reshape(-1, 1) * self.up


def legend_frame(lower, upper, camera_position, camera_target) -> LegendFrame:
    """The legend beside a box (``lower``, ``upper``: the object's bounds),
    on the camera's right, facing the camera (its ``up`` the camera's up),
    as tall as 60 % of the box's largest extent, its foot at the box's
    bottom (above a table the box stands on)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    forward = np.asarray(camera_target, float) - np.asarray(camera_position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:  # looking straight down
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    extent = upper - lower
    height = 0.6 * float(np.max(extent))
    # Half the box's width as seen along ``right``, and a margin.
    half = 0.5 * float(np.abs(right) @ extent) + 0.25 * height
    centre = 0.5 * (lower + upper)
    origin = centre + half * right
    if up[2] > 1e-6:
        origin += (lower[2] - origin[2]) / up[2] * up
    return LegendFrame(origin=origin, right=right, up=up, height=height)


def legend_bar(frame: LegendFrame, prior_variance: float):
    """The colour bar: (V (3, k), F (3, m), colours (3, k), variance (k,)):
    two columns of vertices, variance 0 at the bottom to ``prior_variance``
    at the top, linear in height, coloured by :func:`variance_colors`."""
    rows = np.linspace(0.0, 1.0, LEGEND_ROWS + 1)
    width = 0.12 * frame.height
    u = np.tile([0.0, width], len(rows))
    v = np.repeat(rows * frame.height, 2)
    variance = np.repeat(rows * prior_variance, 2)
    faces = []
    for i in range(LEGEND_ROWS):
        a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 3, 2 * i + 2
        faces += [(a, b, c), (a, c, d)]
    V = frame.point(u, v).T
    F = np.array(faces, dtype=np.int32).T
    return V, F, variance_colors(variance, prior_variance), variance


def legend_lines(prior_variance: float) -> tuple[str, str, str]:
    """The legend's text: (beside the red end, beside the blue end, beside
    the middle)."""
    return (
        f"red: {prior_variance:.3g} = prior 1/l (not known)",
        "blue: 0 (certain, touched)",
        "GP variance on the learned\nsurface; black mark: its\nlargest value now",
    )


def _label_obj(directory: Path, frame: LegendFrame, prior_variance: float) -> Path:
    """A textured quad right of the bar, its text drawn by matplotlib."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    aspect = 2.1  # width / height of the quad
    top, bottom, middle = legend_lines(prior_variance)
    figure = Figure(figsize=(aspect * 2.0, 2.0), dpi=160)
    figure.patch.set_facecolor((0.97, 0.97, 0.97))
    style = {"fontsize": 14, "va": "center", "ha": "left", "color": "black"}
    figure.text(0.03, 0.92, top, **style)
    figure.text(0.03, 0.5, middle, **{**style, "fontsize": 13})
    figure.text(0.03, 0.08, bottom, **style)
    FigureCanvasAgg(figure).print_png(directory / "legend_label.png")
    x0 = 0.17 * frame.height
    corners = frame.point(
        [x0, x0 + aspect * frame.height, x0 + aspect * frame.height, x0],
        [0.0, 0.0, frame.height, frame.height],
    )
    (directory / "legend_label.mtl").write_text(
        "newmtl legend\nKa 0 0 0\nKd 0 0 0\nKs 0 0 0\nKe 1 1 1\n"
        "map_Ke legend_label.png\n"
    )
    normal = np.cross(frame.right, frame.up)
    lines = ["mtllib legend_label.mtl", "usemtl legend"]
    lines += ["v {:.6f} {:.6f} {:.6f}".format(*c) for c in corners]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    lines += ["vn {:.6f} {:.6f} {:.6f}".format(*normal)]
    lines += ["f 1/1/1 2/2/1 3/3/1", "f 1/1/1 3/3/1 4/4/1"]
    path = directory / "legend_label.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def draw_variance_legend(
    meshcat, frame: LegendFrame, prior_variance: float, path: str = LEGEND
) -> None:
    """Draws the variance legend under ``path``: ``bar`` (the colour map from
    0, blue, to the prior variance, red), ``label`` (its text) and ``max``
    (a black mark at the surface's largest variance, hidden until
    :func:`mark_variance_max` places it)."""
    V, F, colors, _ = legend_bar(frame, prior_variance)
    meshcat.Delete(path)
    meshcat.SetTriangleColorMesh(
        f"{path}/bar",
        np.asfortranarray(V),
        np.asfortranarray(F),
        np.asfortranarray(colors),
    )
    with tempfile.TemporaryDirectory() as directory:
        meshcat.SetObject(
            f"{path}/label",
            Mesh(str(_label_obj(Path(directory), frame, prior_variance))),
        )
    width = 0.12 * frame.height
    meshcat.SetObject(
        f"{path}/max/mark",
        Box(1.6 * width, 0.2 * width, 0.025 * frame.height),
        Rgba(0.05, 0.05, 0.05, 1.0),
    )
    meshcat.SetProperty(f"{path}/max", "visible", False)


UNLEARNED_PATH = f"{PREFIX}/unlearned"
"""Meshcat path of the reachable true surface not learned (coverage.py)."""


def show_unlearned(
    meshcat, points, *, path: str = UNLEARNED_PATH, max_points: int = 20000
) -> None:
    """Draws the reachable true surface points a run has not learned
    (:class:`drake_tactile.coverage.RunCoverage`'s ``unlearned``) as an orange
    point cloud at ``path`` (every k-th point beyond ``max_points``); nothing
    when there are none."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    meshcat.Delete(path)
    if not len(P):
        return
    P = P[:: max(1, -(-len(P) // max_points))]
    cloud = PointCloud(len(P), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = P.T
    orange = np.array([[255], [140], [0]], dtype=np.uint8)
    cloud.mutable_rgbs()[:] = np.repeat(orange, len(P), axis=1)
    meshcat.SetObject(path, cloud, point_size=0.006)


def mark_pose(
    frame: LegendFrame, prior_variance: float, value: float
) -> RigidTransform:
    """Pose of the legend's black mark at ``value`` on the bar."""
    fraction = float(np.clip(value / prior_variance, 0.0, 1.0))
    rotation = RotationMatrix(
        np.column_stack([frame.right, np.cross(frame.up, frame.right), frame.up])
    )
    centre = frame.point(0.06 * frame.height, fraction * frame.height)[0]
    return RigidTransform(rotation, centre)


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
      Meshcat object per extraction, shown only from its extraction time on.
      With ``keep_surfaces`` (for a recording) every surface stays in
      Meshcat, hidden once replaced, so the replay shows the surface grow:
      about 100 kB of Meshcat memory per surface, one per extraction
      (docs/history/performance-2026-12-23.md, the soak). Without it each new
      surface deletes the last (live viewing, memory flat);
    - the travelled path of the tip and the tactile points (on-surface dark,
      free-space light), drawn in chunks that appear over time;
    - arrows at the contact point for the GP normal (red), the variance
      gradient (black), its tangent projection (turquoise) and the
      exploration direction (green), as in the paper's Fig. 3b.
    - with a ``legend`` frame, the variance legend (:func:`draw_variance_legend`)
      under ``/legend``, its black mark moved to the largest variance on
      each new surface, and that value in the ``variance max`` slider of
      the controls panel (live only: controls are not recorded).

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

    def __init__(
        self,
        *,
        meshcat,
        period: float = 0.1,
        chunk: int = 20,
        legend: LegendFrame | None = None,
        prior_variance: float = 5.0,
        keep_surfaces: bool = True,
    ):
        super().__init__()
        self._meshcat = meshcat
        self._keep_surfaces = bool(keep_surfaces)
        self._chunk = chunk
        self._legend = legend
        self._prior_variance = float(prior_variance)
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
        # The largest variance on the last drawn surface (None before one).
        self.variance_max: float | None = None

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
        if self._legend is not None:
            draw_variance_legend(m, self._legend, self._prior_variance)
            m.SetProperty(f"{LEGEND}/max", "visible", False, time_in_recording=0.0)
            m.DeleteSlider(LEGEND_SLIDER, strict=False)
            prior = self._prior_variance
            m.AddSlider(LEGEND_SLIDER, 0.0, prior, prior / 1000.0, 0.0)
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
        self._mark_variance_max(float(np.max(variance)), t)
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
        if self._keep_surfaces:
            self._show_from(path, t, previous)
        else:
            self._show_from(path, t)
            if previous is not None:
                self._meshcat.Delete(previous)
        self._surface_count += 1

    def _mark_variance_max(self, value: float, t: float):
        first = self.variance_max is None
        self.variance_max = value
        if self._legend is None:
            return
        m = self._meshcat
        path = f"{LEGEND}/max"
        pose = mark_pose(self._legend, self._prior_variance, value)
        m.SetTransform(path, pose, time_in_recording=t)
        if first:
            m.SetProperty(path, "visible", True, time_in_recording=t)
            m.SetProperty(path, "visible", True)
        m.SetSliderValue(LEGEND_SLIDER, value)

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


def add_visualization(
    builder, scene_graph, meshcat, scenario, spec, *, keep_surfaces: bool = True
) -> None:
    """Adds Drake's MeshcatVisualizer and the SurfaceVisualizer to a builder.

    Only Meshcat is used: no LCM publishers (which would send UDP multicast).
    ``keep_surfaces`` as in :class:`SurfaceVisualizer`.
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
    lower, upper = scenario_object(scenario).bounds
    visualizer = builder.AddNamedSystem(
        "surface_visualizer",
        SurfaceVisualizer(
            meshcat=meshcat,
            legend=legend_frame(lower, upper, *camera_pose(scenario)),
            prior_variance=1.0 / scenario.gp.length_scale,
            keep_surfaces=keep_surfaces,
        ),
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
