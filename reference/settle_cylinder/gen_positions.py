#!/usr/bin/env python3
"""Initial positions for the settle_cylinder scene (issue 6), standard library only.
Simple-cubic lattice, spacing 2.1 mm: columns at (2.1 i, 2.1 j) mm for all integers i, j with
sqrt(x^2 + y^2) <= 18 mm (233 columns), layers at z = 1.0 + 2.1 k mm, k = 0 .. LAYERS-1.
Each centre's x and y (not z) are then offset by independent draws of random.Random(SEED).uniform(-4e-5, 4e-5) m,
drawn in the order: layer k ascending, then i ascending (-9..9), then j ascending (-9..9); x draw then y draw.
Radius 1.0e-3 m for all. LAYERS = 21 -> N = 4893; LAYERS = 86 -> N = 20038.
Usage: gen_positions.py SEED LAYERS OUT.csv [OUT.data]
Writes CSV 'x,y,z,r' (m, %.17g) and optionally a LAMMPS/LIGGGHTS data file (atom_style sphere / granular:
'id type diameter density x y z')."""
import math, random, sys

SPACING = 2.1e-3; RFILL = 18.0e-3; Z0 = 1.0e-3; JITTER = 4.0e-5; RAD = 1.0e-3; RHO = 2500.0

def positions(seed, layers):
    rng = random.Random(seed)
    cols = [(i, j) for i in range(-9, 10) for j in range(-9, 10)
            if math.hypot(i * SPACING, j * SPACING) <= RFILL + 1e-12]
    out = []
    for k in range(layers):
        z = Z0 + k * SPACING
        for i, j in cols:
            dx = rng.uniform(-JITTER, JITTER)
            dy = rng.uniform(-JITTER, JITTER)
            out.append((i * SPACING + dx, j * SPACING + dy, z, RAD))
    return out

def main():
    seed, layers, csv = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    p = positions(seed, layers)
    with open(csv, 'w') as f:
        f.write('x,y,z,r\n')
        for x, y, z, r in p:
            f.write('%.17g,%.17g,%.17g,%.17g\n' % (x, y, z, r))
    if len(sys.argv) > 4:
        ztop = 0.01 + max(q[2] for q in p)
        with open(sys.argv[4], 'w') as f:
            f.write('granudem settle_cylinder seed %d layers %d\n\n%d atoms\n1 atom types\n\n' % (seed, layers, len(p)))
            f.write('-0.021 0.021 xlo xhi\n-0.021 0.021 ylo yhi\n-0.001 %.6f zlo zhi\n\nAtoms\n\n' % ztop)
            for n, (x, y, z, r) in enumerate(p, 1):
                f.write('%d 1 %.17g %.17g %.17g %.17g %.17g\n' % (n, 2 * r, RHO, x, y, z))
    print('wrote %d particles (seed %d, %d layers)' % (len(p), seed, layers))

if __name__ == '__main__':
    main()
