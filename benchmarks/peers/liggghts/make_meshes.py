#!/usr/bin/env python3
"""Writes the two ASCII STL meshes in.peening reads (metres).

nozzle_disc.stl: the insertion face of fix insert/stream, a disc in the plane z = 0 centred at
  the origin with normal +z (the deck rotates and moves it onto the nozzle exit). LIGGGHTS puts
  shot centres inside the face (all_in no), so its radius is d_n/2 - R, like peendem's
  CircularNozzle, which keeps the whole shot inside the bore. The disc is a fan of n triangles
  whose radius is scaled so the polygon has the circle's area (pi r^2).
target_square.stl: the top face of the paper's 30 mm cube, the square |x|, |y| <= 15 mm at z = 0,
  two triangles, normal +z. LIGGGHTS keeps mesh elements inside the simulation box, so the rest
  of the cube (below the deletion box) is not part of the mesh; shots only reach the top face.

Usage: make_meshes.py [--nozzle-diameter 8e-3] [--shot-radius 0.29e-3] [--segments 64]
                      [--side 30e-3] [--outdir .]
"""
import argparse
import math
import os


def facet(normal, a, b, c):
    f = lambda v: " ".join(f"{x:.9e}" for x in v)
    return (f"  facet normal {f(normal)}\n    outer loop\n"
            f"      vertex {f(a)}\n      vertex {f(b)}\n      vertex {f(c)}\n"
            f"    endloop\n  endfacet\n")


def write_stl(path, name, triangles):
    with open(path, "w") as out:
        out.write(f"solid {name}\n")
        for a, b, c in triangles:
            out.write(facet((0.0, 0.0, 1.0), a, b, c))
        out.write(f"endsolid {name}\n")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--nozzle-diameter", type=float, default=8e-3)
    p.add_argument("--shot-radius", type=float, default=0.29e-3)
    p.add_argument("--segments", type=int, default=64)
    p.add_argument("--side", type=float, default=30e-3)
    p.add_argument("--outdir", default=os.path.dirname(os.path.abspath(__file__)))
    a = p.parse_args()
    if a.nozzle_diameter <= 2 * a.shot_radius or a.segments < 3 or a.side <= 0:
        p.error("need nozzle-diameter > 2 shot-radius > 0, segments >= 3, side > 0")

    n = a.segments
    r_centres = 0.5 * a.nozzle_diameter - a.shot_radius
    # Regular n-gon of circumradius rho has area n/2 rho^2 sin(2 pi / n); equate to pi r^2.
    rho = r_centres * math.sqrt(2 * math.pi / (n * math.sin(2 * math.pi / n)))
    rim = [(rho * math.cos(2 * math.pi * k / n), rho * math.sin(2 * math.pi * k / n), 0.0)
           for k in range(n)]
    disc = [((0.0, 0.0, 0.0), rim[k], rim[(k + 1) % n]) for k in range(n)]
    write_stl(os.path.join(a.outdir, "nozzle_disc.stl"), "nozzle_disc", disc)

    h = 0.5 * a.side
    c = [(-h, -h, 0.0), (h, -h, 0.0), (h, h, 0.0), (-h, h, 0.0)]
    write_stl(os.path.join(a.outdir, "target_square.stl"), "target_square",
              [(c[0], c[1], c[2]), (c[0], c[2], c[3])])
    print(f"nozzle_disc.stl: {n} triangles, centre-disc radius {r_centres:.6g} m "
          f"(polygon circumradius {rho:.6g} m); target_square.stl: side {a.side:.6g} m")


if __name__ == "__main__":
    main()
