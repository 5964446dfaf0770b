"""Scenarios: the data that defines one exploration run.

One dataclass per concern, a comment with the unit above every field, and
defaults that run. Named scenarios live in ``scenarios/*.yaml`` and are loaded
with :func:`pydrake.common.yaml.yaml_load_typed`, which rejects unknown keys.
"""

import dataclasses as dc
import math
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from drake_tactile.geometry import hull_volume_ratio
from drake_tactile.objects import GroundTruthObject, make_object
from drake_tactile.robots.registry import ROBOT_KINDS

__all__ = [
    "ControllerConfig",
    "FaultConfig",
    "GpConfig",
    "ObjectConfig",
    "PlacementError",
    "PlantConfig",
    "PushConfig",
    "PoseConfig",
    "ProbeConfig",
    "RobotConfig",
    "Scenario",
    "ScenarioError",
    "SensorConfig",
    "StopConfig",
    "StrategyConfig",
    "ViewerConfig",
    "is_convex",
    "load_scenario",
    "override_scenario",
    "scenario_names",
    "scenario_object",
    "scenario_to_dict",
    "touched_part_radius",
    "validate_scenario",
]

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or does not make sense."""


class PlacementError(ScenarioError):
    """The object's pose or size conflicts with the robot's start or its
    workspace (a sweep records such a drawn case as not run)."""


@dc.dataclass
class ObjectConfig:
    """The unknown object (see :mod:`drake_tactile.objects`)."""

    # One of box, sphere, cylinder, ellipsoid, salad_bowl, mesh.
    shape: str = "box"
    # Object frame origin in world [m] (the shape's docstring says which point).
    position: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Turn of the object about the vertical axis through `position` [rad].
    yaw: float | None = None
    # Box edge lengths [m].
    size: list[float] | None = None
    # Sphere / cylinder radius [m].
    radius: float | None = None
    # Cylinder / salad bowl height [m].
    height: float | None = None
    # Ellipsoid semi-axes [m].
    radii: list[float] | None = None
    # Salad bowl rim diameter [m].
    diameter: float | None = None
    # Salad bowl wall thickness [m].
    wall_thickness: float | None = None
    # Salad bowl turned over, resting on its rim (position: rim centre on
    # the table top).
    upside_down: bool | None = None
    # Box / cylinder stand on a support plane (floor) instead of floating.
    on_support: bool | None = None
    # Watertight .obj/.stl file for shape "mesh" (relative to the scenario file).
    path: str | None = None
    # Shape "mesh": factor on the file's coordinates [-].
    scale: float | None = None
    # A free body resting on its support under gravity instead of welded to
    # the world (only for an object that stands on a support; docs/
    # decisions.md, "Resting objects").
    free: bool = False
    # A free object's mass [kg] (default 1), or its density [kg/m^3]
    # instead; the inertia is the solid shape's at uniform density.
    mass: float | None = None
    density: float | None = None
    # Coulomb friction of the object against its support, static = dynamic
    # [-] (default 0.3).
    friction: float | None = None
    # Friction between the object and the probe [-], below 0.6 (Drake
    # combines the two surfaces' as 2 a b / (a + b), and the probe's is
    # 0.3); default Drake's combination of `friction` with the probe's.
    probe_friction: float | None = None

    def params(self) -> dict:
        """The non-empty shape parameters, as keyword arguments."""
        skip = {"shape", "free", "mass", "density", "friction", "probe_friction"}
        return {
            f.name: getattr(self, f.name)
            for f in dc.fields(self)
            if f.name not in skip and getattr(self, f.name) is not None
        }


@dc.dataclass
class PoseConfig:
    """A pose in world: a position [m] and roll, pitch, yaw [rad]."""

    xyz: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dc.dataclass
class ProbeConfig:
    """The probe sphere welded to an arm's ``tip_link`` (kind "arm")."""

    # Radius [m].
    radius: float = 0.02
    # Its centre in the tip link's frame [m]; its direction is the probe's
    # axis (the tip link's z axis when zero).
    offset: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.05])
    # Mass [kg].
    mass: float = 0.05


@dc.dataclass
class RobotConfig:
    """Which robot explores, and where it starts."""

    # "cylinder" (the paper's 6-DoF simulation robot), "pr2", or "arm" (any
    # arm from its URDF: model, base_link, tip_link, probe below).
    kind: str = "cylinder"
    # Initial position of the tip (ball) centre in world [m].
    initial_tip_position: list[float] = dc.field(
        default_factory=lambda: [0.0, -0.45, 0.05]
    )
    # The only prior: the object lies somewhere along this direction (unit-less).
    approach_direction: list[float] = dc.field(default_factory=lambda: [0.0, 1.0, 0.0])
    # Workspace limit task: keep the tip centre above this height [m]; None = off.
    min_tip_height: float | None = None
    # ... and below this height [m] (keeps a probe from rolling over an edge).
    max_tip_height: float | None = None
    # PR2 only: torso lift joint position [m].
    torso_height: float = 0.10
    # PR2 only: base_footprint position in world [m] and yaw [rad].
    base_position: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_yaw: float = 0.0
    # Arm: its description, a .urdf or .sdf path (relative to the scenario)
    # or a package:// URL (example-robot-data's, once installed). PR2: None
    # for our model (models/pr2/pr2.sdf) or the PR2's own pr2.urdf
    # (package://example-robot-data/robots/pr2_description/urdf/pr2.urdf).
    model: str | None = None
    # Arm only: the link welded to the world at base_pose, and the link the
    # probe is welded to.
    base_link: str | None = None
    tip_link: str | None = None
    base_pose: PoseConfig = dc.field(default_factory=PoseConfig)
    probe: ProbeConfig = dc.field(default_factory=ProbeConfig)
    # Arm only: the probe's axis at the start, in world (the start posture's
    # IK puts the probe at initial_tip_position pointing along this).
    tip_pointing: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, -1.0])
    # Arm only: the controlled joints (default: every movable joint from
    # base_link to tip_link); the others are welded at zero.
    joints: list[str] | None = None


@dc.dataclass
class SensorConfig:
    """Tactile sensing (the paper: contact when the force exceeds 1 N)."""

    # "contact_point" (the plant's contact point) or "wrist_force" (a wrist
    # force/torque reading turned into a point on the known tip sphere).
    mode: str = "contact_point"
    # Contact is declared above this normal force [N].
    force_threshold: float = 1.0
    # The GP and the strategy take a contact only once the force has stayed
    # above the threshold this long [s] (a debounce against noise crossing
    # it for a reading or two; docs/reliability.md); 0 = at once, the paper.
    # The shipped cylinder scenarios but sphere_normal_finding use 0.005
    # (docs/decisions.md); the PR2's were not measured with it.
    contact_confirm_time: float = 0.0
    # When a reading is missing (faults.dropout_*: the driver got no new
    # packet), the GP and the controllers keep the last one that came for
    # at most this long [s], then read no contact, and the joint controller
    # presses with the last force felt instead of pushing on
    # (docs/reliability.md); 0 = a missing reading reads as zero force and
    # the push goes on.
    hold_missing_time: float = 0.05


@dc.dataclass
class GpConfig:
    """GP implicit surface, eqs. (1)-(7), and its surface extraction."""

    # Kernel length scale l of eq. (7) [m].
    length_scale: float = 0.2
    # Observation noise sigma_n [-] (targets are 0/1).
    noise_std: float = 0.3
    # Prior mean m [-] ("most of space is empty").
    prior_mean: float = 1.0
    # In contact, also add the tip centre with target 1 at each update: the
    # inside of the tip is free space, and the pair tells the GP which side
    # of the contact is outside (docs/decisions.md); False: the paper, one
    # observation per update.
    tip_free_space_in_contact: bool = False
    # The target those tip centres get [-]: 1 says "free space" as loudly as
    # a point far from the object; a smaller value says "free, but near the
    # surface" (about the tip's radius over the distance at which space
    # counts as fully free), which keeps the GP from extrapolating the steep
    # 0-to-1 step over the tip's radius into phantom walls (docs/decisions.md).
    tip_free_space_target: float = 1.0
    # The length scales the run's final surface may take [m]: at the end
    # the one the data make most likely (type-II maximum likelihood,
    # gpis.fit_length_scale) is fitted to all the data and its surface is
    # the learned surface (surface.obj and the scores); U (8) stays the
    # exploration's, on length_scale. Empty: the final surface at
    # length_scale, the paper (docs/decisions.md, "The final surface's
    # length scale").
    refit_length_scales: list[float] = dc.field(default_factory=list)
    # The learned surface keeps only its connected parts that come within
    # this distance of a contact [m]: with many observations the mean can
    # also cross zero far from every contact, a part no contact came near
    # (surface.touched_parts; docs/decisions.md, "Parts no contact came
    # near"). It applies to every learned surface of a sliding run: U (8),
    # the scores, surface.obj, what show and Meshcat draw; the strategies
    # plan on their own meshes, and the point-probing baselines keep every
    # part. 0: every part, the paper.
    touched_part_radius: float = 0.0
    # Period of the data-collection / GP update loop [s] (the paper: 5 Hz).
    update_period: float = 0.2
    # Period of the (slower) surface extraction and metrics [s].
    surface_period: float = 2.0
    # Marching-cubes grid spacing [m].
    surface_resolution: float = 0.02
    # Workspace in which the surface is extracted: lower and upper corner [m].
    workspace_lower: list[float] = dc.field(
        default_factory=lambda: [-0.45, -0.45, -0.3]
    )
    workspace_upper: list[float] = dc.field(default_factory=lambda: [0.45, 0.45, 0.3])

    def model_params(self) -> dict:
        """The keyword arguments of ``GPImplicitSurface`` (eqs. 1-7)."""
        return {
            "length_scale": self.length_scale,
            "noise_std": self.noise_std,
            "prior_mean": self.prior_mean,
        }


@dc.dataclass
class StrategyConfig:
    """Exploration strategy (section VI) and its acquisition function."""

    # "greedy" (eq. 28) or "global" (eq. 29, receding horizon) sliding;
    # "frontier", the greedy step until the tip re-treads covered ground, then
    # a path to the nearest part of the learned surface no contact has come
    # near (strategies.FrontierStrategy; not in the paper); or a
    # point-probing baseline, "random_probing" or "active_probing" (Fig. 3e/f;
    # no closed loop: the paper's travel-cost model, drake_tactile.probing).
    kind: str = "greedy"
    # "variance" (eq. 9) or "normal_finding" (eq. 30).
    acquisition: str = "variance"
    # Greedy step length alpha of eq. (28) [m].
    alpha: float = 0.04
    # Desired normals for normal finding, visited in order [-].
    desired_normals: list[list[float]] = dc.field(default_factory=list)
    # A goal normal counts as found when a exceeds this for `converged_time`.
    converged_value: float = 0.95
    # Which normal n enters (30) while in contact: "gp", the GP normal n_F
    # (the paper), or "contact", the measured one, the tip centre minus the
    # contact point; greedy then steps along the tangential part of n_d
    # (strategies.normal_servo_direction; docs/decisions.md).
    normal_feedback: str = "gp"
    # With "contact": inside this angle to n_d the greedy step shrinks with
    # sin(angle) (full length outside), so the tip settles on the goal [deg].
    servo_slowdown_deg: float = 10.0
    # [s]
    converged_time: float = 1.0
    # Range restriction (31)-(32): no exploration below this height [m]; None = off.
    z_limit: float | None = None
    # Penalty weight c of eq. (32) [1/m^2].
    z_penalty: float = 100.0
    # Global and frontier strategies: length of the planned path actually
    # followed [m].
    horizon: float = 0.10
    # Global and frontier strategies: re-plan period [s].
    replan_period: float = 1.0
    # Global and frontier strategies: marching-cubes spacing of the planning
    # mesh [m].
    plan_resolution: float = 0.03
    # Frontier: a contact covers the learned surface within this distance
    # [m] (the coverage score's radius, docs/decisions.md "Coverage").
    frontier_radius: float = 0.05
    # Frontier: the tip re-treads covered ground when a contact older than
    # this lies within frontier_radius of it [s].
    frontier_recent_time: float = 5.0
    # Frontier: a frontier target not reached within this time is given up
    # (the learned surface there may be no surface at all) [s].
    frontier_patience: float = 20.0
    # The variance acquisition (9) and its gradient (6) in float32 (the GP
    # model, its mean, U and the scores stay float64): about half the cost of
    # these solves past a few thousand points, ~1e-5 absolute error
    # (docs/history/performance-2026-12-23.md, docs/decisions.md). False: float64.
    single_precision: bool = True


@dc.dataclass
class ControllerConfig:
    """Task-space IK (17)-(19), joint PD (20)-(23) and the limit-force law."""

    # Contact-keeping velocity reference along -n_F, eq. (11) [m/s].
    push_speed: float = 0.05
    # Weight of the contact-keeping velocity task [-].
    push_weight: float = 1.0
    # IK weight that holds the tip's normal coordinate where it is in the
    # position system (18) [-]; 0 leaves the normal free, the paper's (14)
    # (tasks.contact_velocity_task, docs/controller.md).
    normal_hold_weight: float = 0.0
    # Tangent-plane stiffness k of eq. (14) [-] (task importance).
    tangent_stiffness: float = 1.0
    # Tangent-plane damping weight [-].
    tangent_damping: float = 1.0
    # Force at which the sideways step reaches full length [N].
    gate_force: float = 2.0
    # Weight of the measured contact normal (the contact force's direction)
    # blended into the GP normal n_F of the tasks while in contact [-]; 0 is
    # the paper's pure GP parameterisation.
    measured_normal_weight: float = 0.0
    # What the measured normal is read from while in contact: "force", the
    # contact force's direction, which friction tilts against the sliding
    # (by up to atan(mu), 17 deg at mu 0.3); or "contact_point", the
    # direction from the sensor's contact point to the tip centre, which
    # the sphere's geometry makes the true normal (docs/decisions.md).
    measured_normal_source: str = "force"
    # Longest sideways reference step of (16); longer steps are cut [m].
    max_step: float = 0.04
    # Posture task weights on translations / rotations (cylinder) [-].
    posture_weight: float = 1e-4
    posture_rotation_weight: float = 0.1
    # Joint PD gains: translations [N/m, N s/m], rotations [N m/rad, N m s/rad].
    kp_translation: float = 300.0
    kd_translation: float = 100.0
    kp_rotation: float = 20.0
    kd_rotation: float = 1.0
    # Apply the joint damping Kd (qdot* - qdot) of (20) in two parts: Kd
    # qdot* from the 1 kHz controller and -Kd qdot as the plant's joint
    # damping, which Drake's discrete solver integrates implicitly; False:
    # the controller applies both from the step's starting velocity. Cylinder
    # robot only: its wrist's roll-yaw mode near gimbal lock is light enough
    # (kd dt / I > 2) for the explicit damping to amplify (docs/reliability.md).
    # The shipped cylinder scenarios but sphere_normal_finding set it
    # (docs/decisions.md); off here so
    # that a scenario states it, and the PR2 refuses it.
    implicit_joint_damping: bool = False
    # Which joints implicit_joint_damping moves into the plant: "all", or
    # "wrist" (roll, pitch, yaw only: the light mode is there, and the
    # arm's x, y, z damping, which realises the contact push, stays the
    # controller's). The shipped scenarios use "all": on robust_cylinder_paper
    # "wrist" met the criteria in 46/50, "all" in 48/50 (docs/reliability.md).
    implicit_damping_joints: str = "all"
    # Compliance weight gamma of eq. (22) [-].
    compliance: float = 1.0
    # How the compliance acts: "joint" is the paper's P Kp P, (21)-(23);
    # "cartesian" blends the tip's Cartesian stiffness toward its
    # tangent-plane part (control/joint_pd.py, docs/controller.md).
    compliance_mode: str = "joint"
    # Limit-force law: normal force cap [N], gain, decay time [s].
    force_limit: float = 3.0
    limit_force_gain: float = 50.0
    limit_force_decay_time: float = 0.2
    # Proportional part of the limit-force law [-] (N of pull per N of excess).
    # Judged on sweeps/robust_cylinder_paper.yaml (50 cases, 2026-12-16): with 45
    # instead of 30, 48/50 instead of 47/50 cases met all three robustness
    # criteria, the largest force fell from 5.25 to 4.86 N (docs/results.md).
    limit_force_proportional_gain: float = 45.0
    # The integral pull k_f e never exceeds the measured force F (limit_force.
    # LimitForceConfig.cap_at_force): after lift-off the stored state stops
    # pulling the tip away at once. Off everywhere: on the PR2 a box case
    # then peaked above 3x the limit (docs/decisions.md).
    limit_force_cap_at_force: bool = False
    # Time constant of a first-order low-pass on the force the limit-force
    # law reads [s]; 0 = the raw reading (see docs/controller.md).
    limit_force_filter_time: float = 0.0
    # IK / task-space controller period [s] (the paper: 100 Hz).
    period: float = 0.01
    # Options for exploring objects the scenario knows nothing about
    # (issue 12; docs/controller.md section 7); off by default (the
    # cylinder robot's set), on in the PR2's scenarios.
    # After lift-off, the measured normal of the blend (measured_normal_weight)
    # continues as the direction from the last contact point to the tip, so
    # the push heads back to where the object was felt (tasks.
    # measured_contact_normal); False: the GP normal alone off contact.
    lost_contact_normal: bool = False
    # Inside the height limits' bands, drop the part of the strategy's
    # direction that points into the limit (tasks.height_limited_direction).
    slide_along_height_limits: bool = False
    # Inside the height limits' bands, drop the part of the contact push
    # (-n, eq. 11) that points into the limit, and use that normal for the
    # IK's tasks; the compliance (22) keeps the unlevelled normal
    # (tasks.height_limited_normal).
    level_push_at_height_limits: bool = False
    # A virtual wall at robot.min_tip_height / max_tip_height in the 1 kHz
    # joint controller, outside the compliance projector
    # (control/height_wall.py): stiffness [N/m] (0 = off), damping [N s/m].
    height_wall_stiffness: float = 0.0
    height_wall_damping: float = 50.0
    # With the wall on, leave the IK's height-limit task out (the wall alone
    # holds the limits). Measured on robust_pr2_unseen: more contact and U,
    # but larger force peaks (docs/results.md); off in every shipped file.
    height_wall_only: bool = False
    # A virtual wall in the 1 kHz joint controller inside each controlled
    # joint's hard limits (control/joint_limit_wall.py): the band's width
    # [rad or m] (0 = off), stiffness [N m/rad], damping [N m s/rad].
    joint_limit_wall_band: float = 0.0
    joint_limit_wall_stiffness: float = 20.0
    joint_limit_wall_damping: float = 2.0


@dc.dataclass
class FaultConfig:
    """Faults injected into a run, to try it against them (issue 14,
    docs/reliability.md); all off by default.

    The sensor faults change what the controllers and the GP read; the
    run's bookkeeping (contact fraction, largest contact force) reads the
    true sensor. Every draw is a function of the scenario's seed and the
    time (:mod:`drake_tactile.faults`), so runs stay deterministic.
    """

    # Gaussian noise on every force reading, per axis [N].
    force_noise_std: float = 0.0
    # Gaussian noise on the contact point, per axis [m].
    point_noise_std: float = 0.0
    # Dropouts: the fraction of windows [-] of dropout_duration [s] in
    # which the sensor reads nothing (no contact, zero force).
    dropout_fraction: float = 0.0
    dropout_duration: float = 0.02
    # Spurious contacts: the fraction of windows [-] of spurious_duration
    # [s] in which the tip, in free space, reads a contact of
    # spurious_force [N] along a random direction.
    spurious_fraction: float = 0.0
    spurious_duration: float = 0.2
    spurious_force: float = 2.0
    # A push: an external force on the tip [N], in world, from push_start
    # for push_duration [s]; zero: no push.
    push_force: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    push_start: float = 5.0
    push_duration: float = 0.1
    # A nudge: the object moved by nudge_offset [m], steadily from
    # nudge_time over nudge_duration [s]; zero: never. The GP keeps what it
    # learned of the old pose, and the run is scored against the object
    # where it started.
    nudge_offset: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    nudge_time: float = 10.0
    nudge_duration: float = 0.5

    def sensor_faults_on(self) -> bool:
        """Whether any fault acts on the sensor's reading."""
        return (
            self.force_noise_std > 0
            or self.point_noise_std > 0
            or self.dropout_fraction > 0
            or self.spurious_fraction > 0
        )

    def push_on(self) -> bool:
        return any(f != 0 for f in self.push_force)

    def nudge_on(self) -> bool:
        return any(d != 0 for d in self.nudge_offset)

    def any_on(self) -> bool:
        """Whether any fault is configured (the run then reports them)."""
        return self.sensor_faults_on() or self.push_on() or self.nudge_on()


@dc.dataclass
class StopConfig:
    """When a run ends: whichever comes first."""

    # Path length of the tip [m].
    max_travel: float = 8.0
    # Simulated time [s].
    max_sim_time: float = 300.0
    # Uncertainty measure (8) below which the surface counts as explored [-].
    min_uncertainty: float = 0.0
    # Stop once this share of the learned surface's area (above
    # strategy.z_limit) lies within strategy.frontier_radius of a contact,
    # checked at every surface extraction (surface.covered_fraction: what the
    # robot can tell it has touched, not the true object's coverage) [-];
    # None = off.
    covered_fraction: float | None = None


@dc.dataclass
class ViewerConfig:
    """How Meshcat frames the run, live and in the recording."""

    # Camera position and the point it looks at, in world [m]; None: from
    # the front right above the workspace (run.py's default framing).
    camera_position: list[float] | None = None
    camera_target: list[float] | None = None


@dc.dataclass
class PlantConfig:
    """How Drake simulates contact: the contact fields of Drake's
    ``MultibodyPlantConfig`` and the probe's and the object's contact
    geometry. The defaults are Drake 1.51's own and the shipped models'
    values, so a scenario without a ``plant:`` section runs as before.
    docs/history/performance-2026-12-23.md "The plant's step" measures the choices."""

    # Drake's discrete contact solver: lagged, similar, sap or tamsi.
    discrete_contact_approximation: str = "lagged"
    # Hydroelastic contact surfaces as polygons or triangles.
    contact_surface_representation: str = "polygon"
    # hydroelastic_with_fallback, hydroelastic (every pair hydroelastic; the
    # probe is compliant, the object and the table rigid), point, or
    # point_on_convex: point contact where the object's mesh is convex and
    # hydroelastic_with_fallback where it is not. Drake's point contact
    # treats a mesh as its convex hull, so point is refused on an object
    # that is not convex (drake_tactile/contact_settings.py).
    contact_model: str = "hydroelastic_with_fallback"
    # Edge length of the probe's tetrahedral mesh [m]; None: the robot
    # model's (1 cm on the cylinder robot and the PR2, radius / 3 on an arm).
    probe_resolution_hint: float | None = None
    # Hydroelastic modulus of the probe [Pa]; None: the model's (1e6).
    probe_modulus: float | None = None
    # The probe's stiffness under point contact [N/m] (Drake's
    # point_contact_stiffness); None: Drake's default, set from the plant's
    # penetration allowance (stiff: the probe bounces off at the limit force).
    probe_point_stiffness: float | None = None
    # The probe's Hunt-Crossley dissipation [s/m]; None: the model's (5).
    probe_dissipation: float | None = None
    # The object's contact mesh decimated to at most this many triangles
    # (Meshcat and the metrics keep the full mesh); None: the full mesh.
    object_contact_triangles: int | None = None


@dc.dataclass
class PushConfig:
    """A push after normal finding (``distance`` > 0): once the last goal is
    found, the tip pushes the object at that point along -n_d, the last
    desired normal, for ``distance``, under its own force limit, and the run
    ends when the tip has gone that far along -n_d, when contact has been
    lost for ``lost_contact_time``, or after ``max_time``.

    During the push the contact task (11) pushes along -n_d instead of the
    GP normal at ``speed``, the tangent task gets no strategy step (it only
    damps the tip's motion across -n_d), the joint controller adds a spring
    along -n_d to a reference moving at ``speed``
    (:mod:`drake_tactile.control.push_force`), and the limit-force law caps
    the force at ``force_limit`` instead of
    the exploration's limit (docs/controller.md, section 8).
    """

    # The commanded push distance along -n_d [m]; 0 = no push.
    distance: float = 0.0
    # The limit-force law's limit during the push [N].
    force_limit: float = 10.0
    # The contact task's push velocity during the push [m/s], and the
    # reference's speed (control/push_force.py).
    speed: float = 0.05
    # The push spring's stiffness along -n_d [N/m]: 10 N at 2 cm behind.
    stiffness: float = 500.0
    # Contact lost for this long ends the push [s].
    lost_contact_time: float = 0.2
    # The push's time budget [s].
    max_time: float = 10.0

    def on(self) -> bool:
        return self.distance > 0


@dc.dataclass
class Scenario:
    """Everything one exploration run needs."""

    # A short name for reports.
    name: str = "box_greedy"
    # Seed for every random choice (metrics sampling, start jitter).
    seed: int = 0
    # Discrete plant time step [s].
    time_step: float = 1e-3
    # Standard deviation of a random offset of the start position [m].
    start_jitter: float = 0.0
    object: ObjectConfig = dc.field(default_factory=ObjectConfig)
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    sensor: SensorConfig = dc.field(default_factory=SensorConfig)
    gp: GpConfig = dc.field(default_factory=GpConfig)
    strategy: StrategyConfig = dc.field(default_factory=StrategyConfig)
    controller: ControllerConfig = dc.field(default_factory=ControllerConfig)
    faults: FaultConfig = dc.field(default_factory=FaultConfig)
    stop: StopConfig = dc.field(default_factory=StopConfig)
    viewer: ViewerConfig = dc.field(default_factory=ViewerConfig)
    plant: PlantConfig = dc.field(default_factory=PlantConfig)
    push: PushConfig = dc.field(default_factory=PushConfig)
    # Directory relative paths in the scenario are resolved against.
    base_dir: str = ""


_ROBOTS = ROBOT_KINDS
_STRATEGIES = ("greedy", "global", "frontier", "random_probing", "active_probing")
# The point-probing baselines of Fig. 3e/f (drake_tactile.probing), run under
# the paper's travel-cost model instead of the closed loop.
PROBING_STRATEGIES = ("random_probing", "active_probing")
_ACQUISITIONS = ("variance", "normal_finding")
_SENSOR_MODES = ("contact_point", "wrist_force")
_COMPLIANCE_MODES = ("joint", "cartesian")
_MEASURED_NORMAL_SOURCES = ("force", "contact_point")
_IMPLICIT_DAMPING_JOINTS = ("all", "wrist")
# The values of the plant: section: Drake's MultibodyPlantConfig names, and
# point_on_convex (contact_settings.drake_contact_model).
PLANT_CHOICES = {
    "discrete_contact_approximation": ("lagged", "similar", "sap", "tamsi"),
    "contact_surface_representation": ("polygon", "triangle"),
    "contact_model": (
        "hydroelastic_with_fallback",
        "hydroelastic",
        "point",
        "point_on_convex",
    ),
}
#: A mesh counts as convex, for point contact, when its volume is at least
#: this fraction of its convex hull's (the shipped box, sphere, cylinder and
#: ellipsoid: 1 within 1e-15; the salad bowl 0.15, the bent tube 0.62).
CONVEX_VOLUME_RATIO = 0.999


def is_convex(obj: GroundTruthObject) -> bool:
    """Whether Drake's point contact, which treats a mesh as its convex
    hull, touches ``obj`` itself (its mesh fills CONVEX_VOLUME_RATIO of
    its hull)."""
    return hull_volume_ratio(*obj.triangle_mesh()) >= CONVEX_VOLUME_RATIO


def scenario_names() -> list[str]:
    """The scenarios shipped in ``scenarios/``."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Loads a shipped scenario by name, a YAML file by path, or a YAML string.

    Raises ScenarioError with a one-line message for unknown names, unknown
    keys and values that make no sense.
    """
    text = str(name_or_path)
    path = Path(text)
    if "\n" in text:  # YAML text (too long to stat as a file name)
        data, base_dir = text, Path.cwd()
    elif path.suffix in (".yaml", ".yml") or path.exists():
        if not path.exists():
            raise ScenarioError(f"scenario file not found: {path}")
        data, base_dir = path.read_text(), path.resolve().parent
    elif (SCENARIO_DIR / f"{text}.yaml").exists():
        data, base_dir = (SCENARIO_DIR / f"{text}.yaml").read_text(), SCENARIO_DIR
    elif ":" in text:
        data, base_dir = text, Path.cwd()
    else:
        raise ScenarioError(
            f"unknown scenario '{text}'; shipped: {', '.join(scenario_names())}"
        )
    label = text if "\n" not in text else "<inline YAML>"
    scenario = _load_typed(data, f"bad scenario {label}")
    if not scenario.base_dir:
        scenario.base_dir = str(base_dir)
    validate_scenario(scenario)
    return scenario


def first_line(e: BaseException) -> str:
    """The first line of an exception's message (its type if it has none),
    for the one-line errors the CLI prints."""
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _load_typed(data: str, what: str, defaults: Scenario | None = None) -> Scenario:
    """``yaml_load_typed`` into a Scenario; any schema error -> ScenarioError."""
    try:
        if defaults is None:
            return yaml_load_typed(schema=Scenario, data=data)
        return yaml_load_typed(schema=Scenario, data=data, defaults=defaults)
    except AssertionError as e:
        # pydrake's loader asserts when a mapping is given a scalar.
        raise ScenarioError(f"{what}: a section got the plain value {e}") from None
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{what}: {first_line(e)}") from None
    except Exception as e:  # PyYAML's YAMLError (malformed YAML)
        raise ScenarioError(f"{what}: malformed YAML: {first_line(e)}") from None


def override_scenario(scenario: Scenario, assignments) -> Scenario:
    """A copy of ``scenario`` with dotted-key assignments applied.

    Each assignment is ``"KEY=VALUE"``: ``KEY`` a dotted field path such as
    ``controller.compliance`` or ``robot.max_tip_height``, ``VALUE`` a YAML
    value (``0.8``, ``[0, -1, 0.1]``, ``true``, ``null``). They are merged
    over the scenario with ``yaml_load_typed(..., defaults=scenario)``, the
    way a YAML file is read, so unknown fields raise; the result is
    validated. Raises ScenarioError with a one-line message.
    """
    merged = scenario
    for assignment in assignments:
        key, sep, value_text = str(assignment).partition("=")
        key = key.strip()
        parts = key.split(".")
        if not sep or not key or not all(part.strip() for part in parts):
            raise ScenarioError(
                f"bad override '{assignment}'; use KEY=VALUE with a dotted key, "
                "e.g. controller.compliance=0.8"
            )
        try:
            value = yaml_load(data=f"value: {value_text}")["value"]
        except Exception as e:  # PyYAML's yaml.YAMLError; PyYAML is not imported here
            raise ScenarioError(
                f"bad YAML value in override '{assignment}': {first_line(e)}"
            ) from None
        tree = value
        for part in reversed(parts):
            tree = {part.strip(): tree}
        merged = _load_typed(
            yaml_dump(tree), f"bad override '{assignment}'", defaults=merged
        )
    validate_scenario(merged)
    return merged


def scenario_object(scenario: Scenario) -> GroundTruthObject:
    """The ground-truth object a scenario describes (a mesh path relative to
    the scenario's ``base_dir``). Raises ValueError / FileNotFoundError."""
    params = scenario.object.params()
    if scenario.object.shape == "mesh":
        path = Path(params.get("path", ""))
        if not path.is_absolute():
            path = Path(scenario.base_dir) / path
        params["path"] = str(path)
    return make_object(scenario.object.shape, **params)


def touched_part_radius(scenario: Scenario) -> float:
    """The radius a run's learned surfaces are cut to their touched parts
    with (surface.touched_parts): ``gp.touched_part_radius`` for a sliding
    run, 0 (every part) for a point-probing baseline."""
    if scenario.strategy.kind in PROBING_STRATEGIES:
        return 0.0
    return float(scenario.gp.touched_part_radius)


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ScenarioError(message)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def _positive(value, what: str) -> None:
    _check(
        _is_number(value) and value > 0,
        f"{what} must be a positive number, got {value}",
    )


def _nonnegative(value, what: str) -> None:
    _check(
        _is_number(value) and value >= 0, f"{what} must be a number >= 0, got {value}"
    )


def _finite_vector(values, size: int, what: str) -> None:
    _check(
        values is not None
        and len(values) == size
        and all(isinstance(v, (int, float)) and math.isfinite(v) for v in values),
        f"{what} must be {size} finite numbers, got {values}",
    )


def _validate_arm(s: Scenario) -> None:
    """An arm's fields, and its description read (robots/description.py)."""
    from drake_tactile.robots.description import DescriptionError, prepare_robot

    r = s.robot
    for key in ("model", "base_link", "tip_link"):
        _check(
            isinstance(getattr(r, key), str) and getattr(r, key),
            f"robot.{key} is required for robot.kind 'arm'",
        )
    _check(
        _is_number(r.probe.radius) and r.probe.radius > 0,
        f"robot.probe.radius must be a number > 0, got {r.probe.radius}",
    )
    _check(
        _is_number(r.probe.mass) and r.probe.mass > 0,
        f"robot.probe.mass must be a number > 0, got {r.probe.mass}",
    )
    _finite_vector(r.probe.offset, 3, "robot.probe.offset")
    _finite_vector(r.tip_pointing, 3, "robot.tip_pointing")
    _check(math.hypot(*r.tip_pointing) > 0, "robot.tip_pointing must be nonzero")
    _finite_vector(r.base_pose.xyz, 3, "robot.base_pose.xyz")
    _finite_vector(r.base_pose.rpy, 3, "robot.base_pose.rpy")
    try:
        prepare_robot(r, Path(s.base_dir or "."), cache_dir=None)
    except DescriptionError as e:
        raise ScenarioError(str(e)) from None


def _validate_pr2_description(s: Scenario) -> None:
    """The PR2 description robot.model names: the PR2's joints and links."""
    from drake_tactile.robots.description import (
        DescriptionError,
        installed_packages,
        resolve_url,
    )
    from drake_tactile.robots.pr2 import prepare_pr2_description

    try:
        path = resolve_url(s.robot.model, installed_packages(), Path(s.base_dir or "."))
        prepare_pr2_description(path)
    except DescriptionError as e:
        text = str(e)
        if not text.startswith("robot.model"):  # a PR2 link or joint missing
            text = f"robot.model {Path(s.robot.model).name} is no PR2 description: {e}"
        raise ScenarioError(text) from None


def validate_scenario(s: Scenario) -> None:
    """Raises ScenarioError when a value is out of its meaningful range."""
    _check(s.robot.kind in _ROBOTS, f"unknown robot '{s.robot.kind}'; use {_ROBOTS}")
    _check(
        s.strategy.kind in _STRATEGIES,
        f"unknown strategy '{s.strategy.kind}'; use one of {', '.join(_STRATEGIES)}",
    )
    _check(
        s.strategy.acquisition in _ACQUISITIONS,
        f"unknown acquisition '{s.strategy.acquisition}'; use {_ACQUISITIONS}",
    )
    _check(
        s.controller.compliance_mode in _COMPLIANCE_MODES,
        f"unknown controller.compliance_mode '{s.controller.compliance_mode}'; "
        f"use {_COMPLIANCE_MODES}",
    )
    _check(
        s.controller.measured_normal_source in _MEASURED_NORMAL_SOURCES,
        "unknown controller.measured_normal_source "
        f"'{s.controller.measured_normal_source}'; use {_MEASURED_NORMAL_SOURCES}",
    )
    _check(
        s.sensor.mode in _SENSOR_MODES,
        f"unknown sensor mode '{s.sensor.mode}'; use {_SENSOR_MODES}",
    )
    if s.robot.kind == "arm":
        _validate_arm(s)
    if s.robot.kind == "pr2" and s.robot.model is not None:
        _validate_pr2_description(s)
    _finite_vector(s.robot.initial_tip_position, 3, "robot.initial_tip_position")
    _finite_vector(s.robot.approach_direction, 3, "robot.approach_direction")
    _check(
        math.hypot(*s.robot.approach_direction) > 0,
        "robot.approach_direction must be nonzero",
    )
    lo, hi = s.robot.min_tip_height, s.robot.max_tip_height
    for value, key in ((lo, "min_tip_height"), (hi, "max_tip_height")):
        _check(
            value is None or math.isfinite(value),
            f"robot.{key} must be finite, got {value}",
        )
    _check(
        lo is None or hi is None or hi - lo > 0.02,
        f"robot.max_tip_height {hi} must exceed min_tip_height {lo} by more "
        "than the limit task's two 1 cm bands",
    )
    for key in (
        "normal_hold_weight",
        "height_wall_stiffness",
        "height_wall_damping",
        "joint_limit_wall_band",
        "joint_limit_wall_stiffness",
        "joint_limit_wall_damping",
    ):
        _nonnegative(getattr(s.controller, key), f"controller.{key}")
    _check(
        s.controller.implicit_damping_joints in _IMPLICIT_DAMPING_JOINTS,
        "unknown controller.implicit_damping_joints "
        f"'{s.controller.implicit_damping_joints}'; use {_IMPLICIT_DAMPING_JOINTS}",
    )
    _check(
        not s.controller.implicit_joint_damping or s.robot.kind == "cylinder",
        "controller.implicit_joint_damping is available for the cylinder robot only",
    )
    _nonnegative(s.sensor.contact_confirm_time, "sensor.contact_confirm_time")
    _nonnegative(s.sensor.hold_missing_time, "sensor.hold_missing_time")
    _validate_faults(s.faults)
    _validate_plant(s.plant)
    for key in ("camera_position", "camera_target"):
        value = getattr(s.viewer, key)
        if value is not None:
            _finite_vector(value, 3, f"viewer.{key}")
    _finite_vector(s.gp.workspace_lower, 3, "gp.workspace_lower")
    _finite_vector(s.gp.workspace_upper, 3, "gp.workspace_upper")
    _check(
        all(
            a < b
            for a, b in zip(s.gp.workspace_lower, s.gp.workspace_upper, strict=True)
        ),
        "gp.workspace_lower must be below gp.workspace_upper on every axis",
    )
    for what, value in [
        ("time_step", s.time_step),
        ("gp.length_scale", s.gp.length_scale),
        ("gp.noise_std", s.gp.noise_std),
        ("gp.update_period", s.gp.update_period),
        ("gp.surface_period", s.gp.surface_period),
        ("gp.surface_resolution", s.gp.surface_resolution),
        ("strategy.alpha", s.strategy.alpha),
        ("strategy.horizon", s.strategy.horizon),
        ("strategy.replan_period", s.strategy.replan_period),
        ("strategy.plan_resolution", s.strategy.plan_resolution),
        ("strategy.frontier_radius", s.strategy.frontier_radius),
        ("strategy.frontier_recent_time", s.strategy.frontier_recent_time),
        ("strategy.frontier_patience", s.strategy.frontier_patience),
        ("controller.force_limit", s.controller.force_limit),
        ("controller.period", s.controller.period),
        ("stop.max_travel", s.stop.max_travel),
        ("stop.max_sim_time", s.stop.max_sim_time),
    ]:
        _positive(value, what)
    _nonnegative(s.gp.touched_part_radius, "gp.touched_part_radius")
    for value in s.gp.refit_length_scales:
        _check(
            _is_number(value) and value > 0,
            f"gp.refit_length_scales must be positive numbers, got {value!r}",
        )
    _check(
        isinstance(s.gp.tip_free_space_target, (int, float))
        and 0.0 < s.gp.tip_free_space_target <= 1.0,
        f"gp.tip_free_space_target must be in (0, 1], got {s.gp.tip_free_space_target}",
    )
    _check(
        isinstance(s.strategy.servo_slowdown_deg, (int, float))
        and 0.0 < s.strategy.servo_slowdown_deg <= 90.0,
        "strategy.servo_slowdown_deg must be in (0, 90], got "
        f"{s.strategy.servo_slowdown_deg}",
    )
    _check(
        s.strategy.normal_feedback in ("gp", "contact"),
        "strategy.normal_feedback must be 'gp' or 'contact', got "
        f"{s.strategy.normal_feedback!r}",
    )
    _check(
        s.stop.covered_fraction is None
        or (
            isinstance(s.stop.covered_fraction, (int, float))
            and 0.0 < s.stop.covered_fraction <= 1.0
        ),
        "stop.covered_fraction must be in (0, 1] or null, got "
        f"{s.stop.covered_fraction}",
    )
    _check(
        s.strategy.kind != "frontier" or s.strategy.acquisition == "variance",
        "strategy.kind frontier explores for coverage: it needs acquisition variance",
    )
    if s.strategy.acquisition == "normal_finding":
        _check(
            len(s.strategy.desired_normals) > 0,
            "normal_finding needs strategy.desired_normals",
        )
        for n in s.strategy.desired_normals:
            _finite_vector(n, 3, "strategy.desired_normals entry")
            _check(math.hypot(*n) > 0, "a desired normal must be nonzero")
    _validate_object(s)


def _validate_plant(p: PlantConfig) -> None:
    """The plant: section: Drake's names, sizes > 0, a triangle count >= 4."""
    for key, choices in PLANT_CHOICES.items():
        value = getattr(p, key)
        _check(
            value in choices,
            f"unknown plant.{key} {value!r}; use one of {', '.join(choices)}",
        )
    for key in ("probe_resolution_hint", "probe_modulus", "probe_point_stiffness"):
        value = getattr(p, key)
        if value is not None:
            _positive(value, f"plant.{key}")
    if p.probe_dissipation is not None:
        _nonnegative(p.probe_dissipation, "plant.probe_dissipation")
    n = p.object_contact_triangles
    _check(
        n is None or (isinstance(n, int) and not isinstance(n, bool) and n >= 4),
        f"plant.object_contact_triangles must be an integer >= 4, got {n}",
    )


def _validate_faults(f: FaultConfig) -> None:
    """Fault options: amounts >= 0, fractions in [0, 1], durations > 0."""
    for key in (
        "force_noise_std",
        "point_noise_std",
        "spurious_force",
        "push_start",
        "nudge_time",
    ):
        _nonnegative(getattr(f, key), f"faults.{key}")
    for key in ("dropout_fraction", "spurious_fraction"):
        value = getattr(f, key)
        _check(
            isinstance(value, (int, float)) and 0.0 <= value <= 1.0,
            f"faults.{key} must be in [0, 1], got {value}",
        )
    for key in (
        "dropout_duration",
        "spurious_duration",
        "push_duration",
        "nudge_duration",
    ):
        _positive(getattr(f, key), f"faults.{key}")
    _finite_vector(f.push_force, 3, "faults.push_force")
    _finite_vector(f.nudge_offset, 3, "faults.nudge_offset")


def _validate_object(s: Scenario) -> None:
    """The object can be built, lies in the workspace and not on the start."""
    try:
        obj = scenario_object(s)
    except (ValueError, FileNotFoundError, TypeError) as e:
        raise ScenarioError(f"bad object: {first_line(e)}") from None
    _validate_free_object(s, obj)
    _validate_push(s)
    if s.plant.contact_model == "point" and not is_convex(obj):
        ratio = hull_volume_ratio(*obj.triangle_mesh())
        raise ScenarioError(
            f"plant.contact_model point: the {obj.name} is not convex (it fills "
            f"{100 * ratio:.0f} % of its convex hull) and Drake's point contact "
            "would touch its hull; use point_on_convex or hydroelastic_with_fallback"
        )
    lower, upper = obj.bounds
    ws_lower = np.asarray(s.gp.workspace_lower, dtype=float)
    ws_upper = np.asarray(s.gp.workspace_upper, dtype=float)
    if not (np.all(upper > ws_lower) and np.all(lower < ws_upper)):
        raise PlacementError(
            f"the object (bounds {np.round(lower, 3).tolist()} to "
            f"{np.round(upper, 3).tolist()}) lies outside the workspace "
            f"gp.workspace_lower {s.gp.workspace_lower} to gp.workspace_upper "
            f"{s.gp.workspace_upper}"
        )
    start = np.asarray(s.robot.initial_tip_position, dtype=float)
    if not float(obj.signed_distance(start)[0]) > 0.0:
        raise PlacementError(
            f"robot.initial_tip_position {s.robot.initial_tip_position} lies "
            "inside the object"
        )


def _validate_free_object(s: Scenario, obj) -> None:
    """``object.free`` and its mass, density and friction."""
    o = s.object
    _check(isinstance(o.free, bool), f"object.free must be true or false, got {o.free}")
    if o.friction is not None:
        _check(
            _is_number(o.friction) and 0 < o.friction <= 2,
            f"object.friction must be a number in (0, 2], got {o.friction}",
        )
    if o.probe_friction is not None:
        from drake_tactile.robots.common import PROBE_FRICTION

        _check(
            _is_number(o.probe_friction) and 0 < o.probe_friction < 2 * PROBE_FRICTION,
            f"object.probe_friction must be a number in (0, {2 * PROBE_FRICTION:g}) "
            f"(twice the probe's own {PROBE_FRICTION:g}), got {o.probe_friction}",
        )
    for key, (low, high) in {
        "mass": (0.01, 1000.0),
        "density": (10.0, 25000.0),
    }.items():
        value = getattr(o, key)
        if value is None:
            continue
        _check(o.free, f"object.{key} is for a free object; set object.free: true")
        _check(
            _is_number(value) and low <= value <= high,
            f"object.{key} must be a number in [{low:g}, {high:g}], got {value}",
        )
    if not o.free:
        return
    _check(
        s.strategy.kind not in PROBING_STRATEGIES,
        f"object.free is for a sliding run; the {s.strategy.kind} baseline "
        "probes a welded object without simulating it",
    )
    _check(
        s.controller.compliance_mode != "cartesian",
        "controller.compliance_mode 'cartesian' needs a stiffness on every "
        "joint, and a free object's joint has none: use 'joint' with object.free",
    )
    _check(
        o.mass is None or o.density is None,
        "object.mass and object.density both given; give one",
    )
    _check(
        obj.support_height is not None,
        f"object.free needs an object that stands on a support (a bowl, or a "
        f"box or cylinder with on_support: true); this {o.shape} floats",
    )
    _check(
        not s.faults.nudge_on(),
        "faults.nudge_offset moves a welded object; a free object moves itself "
        "(leave the nudge out with object.free: true)",
    )


def _validate_push(s: Scenario) -> None:
    """The ``push:`` section: positive values, and only after normal finding."""
    p = s.push
    _nonnegative(p.distance, "push.distance")
    if not p.on():
        return
    for key in ("force_limit", "speed", "stiffness", "lost_contact_time", "max_time"):
        _positive(getattr(p, key), f"push.{key}")
    _check(
        s.strategy.acquisition == "normal_finding"
        and s.strategy.kind not in PROBING_STRATEGIES,
        "push.distance needs a sliding run with strategy.acquisition "
        "normal_finding: the push starts at the last goal found",
    )
    _check(
        s.object.free,
        "push.distance needs object.free: true (a welded object cannot move)",
    )


def scenario_to_dict(s: Scenario) -> dict:
    """A plain-dict copy for run.json."""
    return dc.asdict(s)
