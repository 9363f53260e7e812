#!/usr/bin/env python3
"""Writes the demonstrated-grasp CSVs of the shipped scenes (run from scenes/grasps/).

The simulator does not exist yet, so grasps and rewards come from a geometric heuristic:
each object has a few ideal grasp sites (palm pose in the object frame, chosen by hand from
its geometry: fingers closing across a handle or a body narrower than the hand's span); a
demonstration is a site perturbed by N(0, 15 mm) in position and N(0, 0.15 rad) per
rotation-vector component, and its reward is

    reward = quality(site) * exp(-0.5 (|dp| / 0.02 m)^2) * exp(-0.5 (|dr| / 0.25 rad)^2)

with dp, dr the offsets from the nearest site. The rewards are to be re-estimated by
simulation once the simulator exists. Parameters are [x, y, z, rx, ry, rz]: palm centre in
metres, then the rotation vector relative to the nominal palm-down hand (scenes/README.md).
"""
import math
import random

SITES = {
    # name: [(site params, quality, count)]
    "paddle": [
        ([-0.12, 0.0, 0.08, 0.0, 0.0, 0.0], 0.9, 13),   # across the handle, from above
        ([0.06, 0.0, 0.07, 0.0, 0.5, 1.57], 0.6, 6),    # pinching the blade tip rim
        ([0.0, 0.06, 0.07, -0.5, 0.0, 0.0], 0.6, 6),    # pinching the blade side rim
    ],
    "watering-can": [
        ([-0.072, 0.0, 0.19, 0.0, 0.0, 0.0], 0.95, 6),  # across the handle's top bar
        ([0.0, 0.0, 0.19, 0.0, 0.0, 0.0], 0.7, 4),      # around the body's rim
    ],
    "wooden-box": [
        ([0.0, 0.0, 0.16, 0.0, 0.0, 0.0], 0.85, 5),     # across the 11 cm width of the lid
        ([0.0, 0.0, 0.16, 0.0, 0.0, 1.57], 0.5, 2),     # along the 17 cm length
    ],
}

HEADER = """# Demonstrated grasps for the {name} scenes (Section 2.6 of the paper: {n} grasps).
# Columns: x, y, z (palm centre in the object frame, metres), rx, ry, rz (rotation vector
# relative to the nominal palm-down hand, radians, in the nominal hand frame), reward in [0, 1].
# PLACEHOLDER REWARDS from a geometric heuristic (distance to hand-chosen grasp sites, see
# make_grasps.py and scenes/README.md), to be re-estimated by simulation later.
x,y,z,rx,ry,rz,reward
"""


def main():
    rng = random.Random(5)
    for name, sites in SITES.items():
        rows = []
        for site, _, count in sites:
            for _ in range(count):
                g = [site[i] + rng.gauss(0.0, 0.015 if i < 3 else 0.15) for i in range(6)]
                best = 0.0
                for s, q, _ in sites:
                    dp = math.dist(g[:3], s[:3])
                    dr = math.dist(g[3:], s[3:])
                    best = max(best, q * math.exp(-0.5 * (dp / 0.02) ** 2) * math.exp(-0.5 * (dr / 0.25) ** 2))
                rows.append(",".join(f"{v:.4f}" for v in g) + f",{best:.3f}")
        with open(f"{name}.csv", "w") as f:
            f.write(HEADER.format(name=name, n=len(rows)) + "\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
