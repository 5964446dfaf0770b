"""The scene in a real MultibodyPlant: the bowl keeps its shape under contact.

A compliant-hydroelastic ball like the PR2's (3 cm radius) is dropped onto
the salad bowl's axis. Upright, it must fall into the hollow and rest on the
inner floor (a convex-hull collision shape would hold it at the rim height);
turned over, it must rest on the flat top.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_tactile.objects import SaladBowl
from drake_tactile.robots.common import make_parser
from drake_tactile.scene import add_scene

RADIUS = 0.03

BALL_SDF = f"""<?xml version="1.0"?>
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="ball">
    <link name="ball">
      <inertial><mass>0.2</mass>
        <inertia><ixx>7.2e-5</ixx><iyy>7.2e-5</iyy><izz>7.2e-5</izz>
          <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>
      </inertial>
      <collision name="collision">
        <geometry><sphere><radius>{RADIUS}</radius></sphere></geometry>
        <drake:proximity_properties>
          <drake:compliant_hydroelastic/>
          <drake:hydroelastic_modulus>1e6</drake:hydroelastic_modulus>
          <drake:mesh_resolution_hint>0.01</drake:mesh_resolution_hint>
          <drake:hunt_crossley_dissipation>5.0</drake:hunt_crossley_dissipation>
          <drake:mu_dynamic>0.3</drake:mu_dynamic>
        </drake:proximity_properties>
      </collision>
    </link>
  </model>
</sdf>
"""


def _rest_height(bowl, tmp_path, drop_height):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    add_scene(plant, bowl, tmp_path)
    make_parser(plant).AddModelsFromString(BALL_SDF, "sdf")
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    x, y, _ = bowl.position
    plant.SetFreeBodyPose(
        plant_context,
        plant.GetBodyByName("ball"),
        RigidTransform([x, y, drop_height]),
    )
    simulator.AdvanceTo(1.5)
    pose = plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName("ball"))
    speed = np.linalg.norm(
        plant.EvalBodySpatialVelocityInWorld(
            plant_context, plant.GetBodyByName("ball")
        ).translational()
    )
    return pose.translation()[2], speed


@pytest.mark.parametrize("upside_down", [False, True])
def test_ball_dropped_on_the_bowl_axis_rests_on_the_true_surface(tmp_path, upside_down):
    z0 = 0.52
    bowl = SaladBowl(position=(0.55, -0.19, z0), upside_down=upside_down)
    top = z0 + bowl.height
    z, speed = _rest_height(bowl, tmp_path, drop_height=top + RADIUS + 0.02)
    if upside_down:
        expected = top + RADIUS  # on the flat top (the foot, turned over)
    else:
        expected = z0 + bowl.wall_thickness + RADIUS  # on the inner floor
    # hydroelastic penetration of a 1e6 Pa ball under 2 N: a few mm
    assert z == pytest.approx(expected, abs=4e-3)
    assert speed < 1e-2
