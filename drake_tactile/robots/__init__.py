"""The robots: one module per robot, what they share, and the registry.

- :mod:`.common`: :class:`~.common.RobotSpec` (what the systems read), the
  tip Jacobian, the model parser, and :class:`~.common.Robot` (what the
  builder calls).
- :mod:`.cylinder`, :mod:`.pr2`: one robot each, ending in its ``ROBOT``.
- :mod:`.registry`: ``robot.kind`` -> ``Robot``.
"""
