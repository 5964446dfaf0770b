"""Use drake-tactile's GP estimator inside your own Drake diagram.

A scripted "touch sensor" slides a contact point around the equator of a
10 cm sphere and back over its top (a TrajectorySource, in place of a
robot); drake-tactile's GpSurfaceEstimator (eqs. 1-8) learns the implicit
surface from it at 5 Hz. The script prints the number of tactile points,
the uncertainty measure U (8) and how far the learned surface lies from
the sphere near the touched band, and with --meshcat draws the surface.

Run from a checkout:
  .venv/bin/python apps/gp_in_your_diagram.py [--meshcat]

docs/tutorial.md walks through it; its pieces (systems, ports, the GpConfig
dataclass) are the ones build_exploration_diagram wires for a robot.
"""

import argparse

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_tactile.scenario import GpConfig
from drake_tactile.systems.gp_estimator import GpSurfaceEstimator

RADIUS = 0.10  # the sphere [m]
TIP_RADIUS = 0.02  # the probe's ball [m]
DURATION = 12.0  # [s]


def contact_path(t: np.ndarray) -> np.ndarray:
    """(3, k) contact points: once around the equator, then over the top."""
    phase = t / DURATION
    around = 2 * np.pi * np.clip(2 * phase, 0, 1)
    over = np.pi * np.clip(2 * phase - 1, 0, 1)
    x = np.cos(around) * np.cos(over)
    y = np.sin(around) * np.ones_like(over)
    z = np.sin(over) * (phase > 0.5)
    P = np.vstack([x, y, z])
    return RADIUS * P / np.linalg.norm(P, axis=0)


def build(meshcat=None):
    builder = DiagramBuilder()
    times = np.linspace(0.0, DURATION, 121)
    points = contact_path(times)
    contact = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, points))
    )
    # The probe's centre sits one ball radius outside the contact point.
    tip = builder.AddSystem(
        TrajectorySource(
            PiecewisePolynomial.FirstOrderHold(
                times, points * (1 + TIP_RADIUS / RADIUS)
            )
        )
    )
    touching = builder.AddSystem(ConstantVectorSource([1.0]))
    config = GpConfig(
        workspace_lower=[-0.2, -0.2, -0.2],
        workspace_upper=[0.2, 0.2, 0.2],
        surface_resolution=0.01,
        surface_period=2.0,
    )
    estimator = builder.AddNamedSystem(
        "gp_estimator", GpSurfaceEstimator(config=config)
    )
    builder.Connect(touching.get_output_port(), estimator.GetInputPort("in_contact"))
    builder.Connect(contact.get_output_port(), estimator.GetInputPort("contact_point"))
    builder.Connect(tip.get_output_port(), estimator.GetInputPort("tip_position"))
    for name in ("gp_model", "num_points", "surface_mesh", "uncertainty"):
        builder.ExportOutput(estimator.GetOutputPort(name), name)
    return builder.Build()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshcat", action="store_true", help="draw the surface")
    args = parser.parse_args()
    diagram = build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(DURATION + 0.01)
    context = simulator.get_context()
    n = int(diagram.GetOutputPort("num_points").Eval(context)[0])
    u = float(diagram.GetOutputPort("uncertainty").Eval(context)[0])
    mesh = diagram.GetOutputPort("surface_mesh").Eval(context)
    V = np.asarray(mesh.vertices)
    # The learned surface near the touched band: within 3 cm of a touch.
    touched = contact_path(np.linspace(0.0, DURATION, 400)).T
    near = np.min(np.linalg.norm(V[:, None] - touched[None], axis=2), axis=1) < 0.03
    error = np.abs(np.linalg.norm(V[near], axis=1) - RADIUS)
    print(f"tactile points: {n}")
    print(f"uncertainty U (8): {u:.4f}")
    print(
        f"learned surface near the touches: {int(near.sum())} vertices, "
        f"distance to the sphere median {100 * np.median(error):.2f} cm, "
        f"max {100 * error.max():.2f} cm"
    )
    if args.meshcat:
        from pydrake.geometry import Meshcat, MeshcatParams, Rgba

        meshcat = Meshcat(MeshcatParams(host="localhost"))
        meshcat.SetTriangleMesh(
            "/learned_surface", V.T, np.asarray(mesh.faces).T, Rgba(0.3, 0.4, 0.9, 1)
        )
        input(f"Meshcat at {meshcat.web_url()}; press Enter to quit. ")


if __name__ == "__main__":
    main()
