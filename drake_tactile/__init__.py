"""drake-tactile: active tactile shape exploration with query paths on Drake.

Implements Driess, Englert and Toussaint, "Active Learning with Query Paths
for Tactile Object Shape Exploration". The math floor (``gpis``, ``surface``,
``acquisition``, ``strategies``, ``objects``, ``metrics``, ``control``) has no
Drake import; ``robots`` holds one module per robot, ``systems`` adapts the
math to Drake LeafSystems and ``diagram`` assembles them around a
MultibodyPlant; ``run``, ``compare`` and ``sweep`` run explorations.
"""

#: The release (CHANGELOG.md); pyproject.toml reads it from here.
__version__ = "0.6.0"
