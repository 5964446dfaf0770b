"""Run one tactile exploration (the same as `drake-tactile explore`).

Usage:
  python apps/explore.py --scenario box_greedy --out out/box_greedy
  python apps/explore.py --scenario box_global --no-meshcat --max-travel 2
  python apps/explore.py --scenario box_greedy --object sphere --seed 3
  python apps/explore.py --scenario pr2_bowl_greedy --set controller.compliance=1.0

Flags override the scenario: --set KEY=VALUE (any field, dotted key and a
YAML value, repeatable), --strategy, --object (a shape name or a .obj/.stl
path), --seed, --max-travel, --sim-time; and --no-meshcat, --wait,
--quiet. Writes run.json, surface.obj, data.npz, uncertainty.png,
hausdorff.png and (with Meshcat) meshcat.html to --out.
"""

import sys

from drake_tactile.cli import main

if __name__ == "__main__":
    if any(a in ("-h", "--help") for a in sys.argv[1:]):
        print(__doc__)
    sys.exit(main(["explore", *sys.argv[1:]]))
