#!/usr/bin/env python3
"""Initial particles for the compression scene (standard library only).
Radii uniform in [0.8, 1.2] mm from random.Random(SEED) (one draw per particle, in creation order), centres on a
simple-cubic lattice of spacing 2.6 mm: columns (2.6 i, 2.6 j) mm, i, j = -4..4 with sqrt(x^2+y^2) <= 8.7 mm,
layers z = 1.3 + 2.6 k mm, k = 0..LAYERS-1 (order: k, i, j ascending); per particle, draws in this order:
radius = uniform(0.8e-3, 1.2e-3), dx = uniform(-1e-4, 1e-4), dy = uniform(-1e-4, 1e-4) (x, y jitter so the lattice
does not fall as stacked columns; no overlaps since 2.6 - 2*0.1 >= 2*1.2 mm).
Usage: gen_packing.py SEED LAYERS OUT.csv [OUT.data [GRAIN]]   (LAYERS = 15 -> N = 555)
GRAIN (0-based, optional): that grain's x moved by +1e-9 m, another trajectory of the same preparation (the peer's
realisations, as granudem's GRANUDEM_COMPRESSION_PERTURB)."""
import math, random, sys
S = 2.6e-3; RF = 8.7e-3; Z0 = 1.3e-3; RHO = 2500.0

def particles(seed, layers):
    rng = random.Random(seed)
    cols = [(i, j) for i in range(-4, 5) for j in range(-4, 5) if math.hypot(i * S, j * S) <= RF + 1e-12]
    out = []
    for k in range(layers):
        for i, j in cols:
            r = rng.uniform(0.8e-3, 1.2e-3)
            dx = rng.uniform(-1e-4, 1e-4)
            dy = rng.uniform(-1e-4, 1e-4)
            out.append((i * S + dx, j * S + dy, Z0 + k * S, r))
    return out

def main():
    seed, layers = int(sys.argv[1]), int(sys.argv[2])
    p = particles(seed, layers)
    if len(sys.argv) > 5:
        g = int(sys.argv[5])
        x, y, z, r = p[g]
        p[g] = (x + 1e-9, y, z, r)
    with open(sys.argv[3], 'w') as f:
        f.write('x,y,z,r\n')
        for q in p: f.write('%.17g,%.17g,%.17g,%.17g\n' % q)
    if len(sys.argv) > 4:
        with open(sys.argv[4], 'w') as f:
            f.write('granudem compression seed %d\n\n%d atoms\n2 atom types\n\n-0.012 0.012 xlo xhi\n-0.012 0.012 ylo yhi\n-0.001 0.05 zlo zhi\n\nAtoms\n\n' % (seed, len(p)))
            for n, (x, y, z, r) in enumerate(p, 1):
                f.write('%d 1 %.17g %.17g %.17g %.17g %.17g\n' % (n, 2 * r, RHO, x, y, z))
    print('wrote %d particles' % len(p))

if __name__ == '__main__':
    main()
