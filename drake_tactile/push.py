"""The push after normal finding (``scenario.push``).

The paper proposes normal finding (30) as a way "to effectively find
locations to push an unknown object" and stops there. Here a run whose
last goal is found may go on to push: the tip pushes the object at that
point along -n_d (the last desired normal) under the push's own force
limit, until it has gone ``push.distance`` along -n_d, lost contact for
``push.lost_contact_time``, or used ``push.max_time``. The diagram's
``push_command`` source switches the controllers (docs/controller.md,
section 8); this module steps the simulator through the push one plant
step at a time and scores it.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

__all__ = [
    "PushResult",
    "push_direction",
    "rotation_angle_deg",
    "run_push",
    "set_push_command",
]

# The Meshcat paths of the push's marks.
_MESHCAT_PATH = "push"


def push_direction(desired_normal) -> np.ndarray:
    """-n_d, the unit direction the tip pushes along."""
    n = np.asarray(desired_normal, dtype=float)
    return -n / np.linalg.norm(n)


def rotation_angle_deg(rpy_start, rpy_end) -> float:
    """The angle [deg] of the rotation between two roll-pitch-yaw poses."""
    from pydrake.math import RollPitchYaw

    R0 = RollPitchYaw(np.asarray(rpy_start, dtype=float)).ToRotationMatrix()
    R1 = RollPitchYaw(np.asarray(rpy_end, dtype=float)).ToRotationMatrix()
    return float(np.degrees(R1.multiply(R0.inverse()).ToAngleAxis().angle()))


@dc.dataclass
class PushResult:
    """What a push did: why it ended, the tip's travel along -n_d, the
    largest contact force and the time out of contact; with a free object
    its displacement (vector, and along -n_d), the angle between that
    displacement and -n_d, and its rotation over the push."""

    end_reason: str
    commanded_distance_m: float
    force_limit_n: float
    direction: list
    duration_s: float
    tip_travel_m: float
    max_force_n: float
    contact_held: bool
    time_out_of_contact_s: float
    object_displacement_m: list | None = None
    object_along_push_m: float | None = None
    direction_error_deg: float | None = None
    object_rotation_deg: float | None = None

    def summary(self) -> dict:
        return dc.asdict(self)


def set_push_command(diagram, context, desired_normal) -> None:
    """Switches the push on against ``desired_normal`` (n_d), or off with
    None, in ``context`` (the diagram's ``push_command`` source)."""
    from drake_tactile.diagram import PUSH_COMMAND

    source = diagram.GetSubsystemByName(PUSH_COMMAND)
    value = source.get_mutable_source_value(source.GetMyMutableContextFromRoot(context))
    if desired_normal is None:
        value.SetFromVector(np.zeros(4))
    else:
        value.SetFromVector(np.concatenate([[1.0], desired_normal]))


#: How often the push checks ``stop_check`` [plant steps].
_CHECK_EVERY = 50


def run_push(ex, meshcat=None, *, stop_check=None) -> PushResult:
    """Pushes from where the run stands (its last goal found), stepping
    ``ex``'s simulator one plant step at a time, and returns the result.

    ``ex`` is the run's exploration (:class:`drake_tactile.run._Exploration`:
    the diagram, its simulator and context, ``port(name)`` and
    ``object_coordinates()``). ``stop_check()`` is asked every
    :data:`_CHECK_EVERY` steps and ends the push with the reason it returns
    (it may raise, as an interrupt does); the run's time budget
    (``stop.max_sim_time``) ends it too."""
    scenario = ex.scenario
    push, dt = scenario.push, scenario.time_step
    d = push_direction(scenario.strategy.desired_normals[-1])
    n_d = -d
    threshold = scenario.sensor.force_threshold
    set_push_command(ex.diagram, ex.context, n_d)
    t_start = float(ex.context.get_time())
    tip0 = np.array(ex.port("tip_position"))
    pose0 = ex.object_coordinates()
    if meshcat is not None:
        _draw_start(meshcat, ex, np.array(ex.port("contact_point")), d, push)
    travel, peak, out_of_contact, lost_for, held = 0.0, 0.0, 0.0, 0.0, True
    reason = "time budget"
    steps = 0
    end = min(t_start + push.max_time, scenario.stop.max_sim_time - ex.t0)
    while True:
        steps += 1
        t = t_start + steps * dt
        if t > end + 1e-9:
            break
        if stop_check is not None and steps % _CHECK_EVERY == 0:
            stopped = stop_check()
            if stopped is not None:
                reason = stopped
                break
        try:
            ex.simulator.AdvanceTo(t)
        except RuntimeError as e:  # the free joint's singularity: tipped over
            if "RpyFloatingMobilizer" not in str(e):
                raise
            reason = "object tipped over"
            break
        force = float(np.linalg.norm(ex.port("contact_force")))
        peak = max(peak, force)
        if force < threshold:
            held = False
            out_of_contact += dt
            lost_for += dt
        else:
            lost_for = 0.0
        travel = float((np.array(ex.port("tip_position")) - tip0) @ d)
        if travel >= push.distance:
            reason = "distance reached"
            break
        if lost_for >= push.lost_contact_time - 1e-12:
            reason = "contact lost"
            break
    set_push_command(ex.diagram, ex.context, None)
    result = PushResult(
        end_reason=reason,
        commanded_distance_m=push.distance,
        force_limit_n=push.force_limit,
        direction=d.tolist(),
        duration_s=float(ex.context.get_time()) - t_start,
        tip_travel_m=travel,
        max_force_n=peak,
        contact_held=held,
        time_out_of_contact_s=out_of_contact,
    )
    if pose0 is not None:
        pose1 = ex.object_coordinates()
        shift = pose1[:3] - pose0[:3]
        length = float(np.linalg.norm(shift))
        result.object_displacement_m = shift.tolist()
        result.object_along_push_m = float(shift @ d)
        result.direction_error_deg = (
            float(np.degrees(np.arccos(np.clip(shift @ d / length, -1.0, 1.0))))
            if length > 1e-9
            else None
        )
        result.object_rotation_deg = rotation_angle_deg(pose0[3:], pose1[3:])
    return result


def _draw_start(meshcat, ex, point, d, push) -> None:
    """Meshcat: the push's direction from the contact point (as long as the
    commanded distance), the goal normal n_d, and the object where the push
    began (a ghost), shown from the push's start in the recording too."""
    from pydrake.geometry import Rgba, SurfaceTriangle, TriangleSurfaceMesh

    t = float(ex.context.get_time())
    lines = {
        "direction": (point, point + push.distance * d, Rgba(0.9, 0.3, 0.0, 1.0)),
        "goal_normal": (point, point - 0.05 * d, Rgba(0.1, 0.6, 0.1, 1.0)),
    }
    for name, (a, b, color) in lines.items():
        meshcat.SetLine(f"{_MESHCAT_PATH}/{name}", np.column_stack([a, b]), 4.0, color)
    if ex.free_joint is not None:
        plant, _ = ex.free_joint
        plant_context = plant.GetMyContextFromRoot(ex.context)
        X = plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName("object"))
        V, F = ex.obj.triangle_mesh()
        # The body's frame is at its starting centre of mass (scene.py).
        V_W = X.multiply((np.asarray(V, dtype=float) - ex.free_com).T).T
        mesh = TriangleSurfaceMesh([SurfaceTriangle(*map(int, f)) for f in F], V_W)
        meshcat.SetObject(
            f"{_MESHCAT_PATH}/object_start", mesh, Rgba(0.2, 0.4, 0.9, 0.25)
        )
        names = ("direction", "goal_normal", "object_start")
    else:
        names = ("direction", "goal_normal")
    for name in names:  # hidden in the recording until the push begins
        meshcat.SetProperty(f"{_MESHCAT_PATH}/{name}", "visible", False, 0.0)
        meshcat.SetProperty(f"{_MESHCAT_PATH}/{name}", "visible", True, t)
