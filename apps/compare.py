"""Point probing against sliding, the paper's Fig. 3e/f (`drake-tactile compare`).

Usage:
  python apps/compare.py --object box --out out/compare [--probes 60] [--seed 0]

Runs random and active point probing (straight-line travel plus 20 cm per
lift-off/touch-down) and the greedy and global sliding scenarios on the
object, then writes compare.json, compare_uncertainty.png and
compare_hausdorff.png (U and Hausdorff distance against travel) to --out.
"""

import sys

from drake_tactile.cli import main

if __name__ == "__main__":
    if any(a in ("-h", "--help") for a in sys.argv[1:]):
        print(__doc__)
    sys.exit(main(["compare", *sys.argv[1:]]))
