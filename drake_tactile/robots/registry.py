"""The robot kinds a scenario can name (``robot.kind``), one module each.

Adding a robot is one module in this package that ends in a
:class:`~drake_tactile.robots.common.Robot` named ``ROBOT``, and its entry
in ``ROBOTS`` below (docs/architecture.md, "Adding a robot").
"""

from __future__ import annotations

from drake_tactile.robots import arm, cylinder, pr2
from drake_tactile.robots.common import Robot

__all__ = [
    "ROBOTS",
    "ROBOT_KINDS",
    "get_robot",
]

#: ``robot.kind`` -> the robot, in the order the scenario errors list them.
ROBOTS: dict[str, Robot] = {
    robot.kind: robot for robot in (cylinder.ROBOT, pr2.ROBOT, arm.ROBOT)
}
#: The kinds a scenario may name.
ROBOT_KINDS: tuple[str, ...] = tuple(ROBOTS)


def get_robot(kind: str) -> Robot:
    """The robot of a ``robot.kind``; a KeyError names the known kinds."""
    try:
        return ROBOTS[kind]
    except KeyError:
        raise KeyError(f"unknown robot '{kind}'; use one of {ROBOT_KINDS}") from None
