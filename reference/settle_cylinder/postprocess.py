#!/usr/bin/env python3
"""settle_cylinder post-processing (standard library only).
Usage: postprocess.py WORKDIR OUTDIR
Reads WORKDIR/log_<peer>_<tag>.txt and final_<peer>_<tag>.dump (written by run.sh), writes
OUTDIR/settle_stats.csv (one row per peer run), OUTDIR/settle_summary.csv (mean and sample std over seeds)
and OUTDIR/throughput.csv.

Definitions (final state = last dump frame, step 60000):
  interior region  : sqrt(x^2+y^2) <= 16 mm (R_cyl - 2d) and 4 mm <= z <= 20 mm (floor + 2d; >= 2d below the
                     free surface, which is at ~27 mm for N = 4893)
  phi_interior     : solid volume inside the region (spheres cut exactly by the region boundary, numerical
                     integration over z of circle-circle intersection areas) / region volume
  phi_bulk         : N * 4/3 pi r^3 / (pi R_cyl^2 * H_top)
  H_top            : max_i (z_i + r_i)
  H_95             : 95th percentile of the centre heights z_i (sorted, linear interpolation between order
                     statistics at rank 0.95*(N-1))
  H_mean           : mean centre height
  contacts         : particle pairs with |x_i - x_j| < r_i + r_j; wall contacts: z_i < r_i (floor),
                     sqrt(x_i^2+y_i^2) > R_cyl - r_i (cylinder)
  Z_pp             : 2 * (particle-particle contacts) / N            (mean coordination, particles only)
  Z_pp_interior    : mean particle-particle contact count of particles whose centre is in the interior region
  Z_with_walls     : (2 * pp contacts + wall contacts) / N
"""
import glob, math, os, re, sys

RCYL = 0.02; D = 2.0e-3; RIN = RCYL - 2 * D; Z0 = 2 * D; Z1 = 20.0e-3
VERSIONS = {'liggghts': 'LIGGGHTS-PUBLIC 3.8.0 (Debian 3.8.0+repack1-9+b2)',
            'lammps': 'LAMMPS 29Sep2021 update 2 (Debian 20220106.git7586adbb6a+ds1-2+b2)'}
NOTE = '"2-core shared machine, numbers are noisy"'

def read_dump(fn):
    frames = []; lines = open(fn).read().split('\n'); k = 0
    while k < len(lines):
        if lines[k].startswith('ITEM: TIMESTEP'):
            step = int(lines[k + 1]); n = int(lines[k + 3]); cols = lines[k + 8].split()[2:]
            atoms = []
            for l in lines[k + 9:k + 9 + n]:
                v = l.split(); d = dict(zip(cols, v))
                atoms.append((float(d['x']), float(d['y']), float(d['z']), float(d['radius'])))
            frames.append((step, atoms)); k += 9 + n
        else:
            k += 1
    return frames

def circ_area(r1, r2, d):
    """area of intersection of two circles, radii r1, r2, centre distance d"""
    if d >= r1 + r2: return 0.0
    if d <= abs(r1 - r2): return math.pi * min(r1, r2)**2
    a1 = r1 * r1 * math.acos(max(-1.0, min(1.0, (d * d + r1 * r1 - r2 * r2) / (2 * d * r1))))
    a2 = r2 * r2 * math.acos(max(-1.0, min(1.0, (d * d + r2 * r2 - r1 * r1) / (2 * d * r2))))
    a3 = 0.5 * math.sqrt(max(0.0, (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)))
    return a1 + a2 - a3

def vol_in_region(x, y, z, r):
    rho = math.hypot(x, y)
    if z + r <= Z0 or z - r >= Z1 or rho - r >= RIN: return 0.0
    if z - r >= Z0 and z + r <= Z1 and rho + r <= RIN: return 4.0 / 3.0 * math.pi * r**3
    lo = max(z - r, Z0); hi = min(z + r, Z1)
    # substitution zeta = z + r sin(t) removes the sqrt end-point singularity; composite Simpson
    tlo = math.asin(max(-1.0, (lo - z) / r)); thi = math.asin(min(1.0, (hi - z) / r)); n = 400
    h = (thi - tlo) / n; s = 0.0
    for k in range(n + 1):
        t = tlo + k * h; w = 1 if k in (0, n) else (4 if k % 2 else 2)
        s += w * circ_area(r * math.cos(t), RIN, rho) * r * math.cos(t)
    return s * h / 3.0

def contacts(atoms):
    cell = 2.2e-3; grid = {}
    for i, (x, y, z, r) in enumerate(atoms):
        grid.setdefault((int(math.floor(x / cell)), int(math.floor(y / cell)), int(math.floor(z / cell))), []).append(i)
    cnt = [0] * len(atoms); npp = 0
    for (cx, cy, cz), members in grid.items():
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    other = grid.get((cx + dx, cy + dy, cz + dz))
                    if not other: continue
                    for i in members:
                        xi, yi, zi, ri = atoms[i]
                        for j in other:
                            if j <= i: continue
                            xj, yj, zj, rj = atoms[j]
                            if (xi - xj)**2 + (yi - yj)**2 + (zi - zj)**2 < (ri + rj)**2:
                                cnt[i] += 1; cnt[j] += 1; npp += 1
    return npp, cnt

def stats(atoms):
    n = len(atoms)
    vp = sum(4.0 / 3.0 * math.pi * a[3]**3 for a in atoms)
    htop = max(a[2] + a[3] for a in atoms)
    zs = sorted(a[2] for a in atoms); q = 0.95 * (n - 1); k = int(q)
    h95 = zs[k] + (zs[min(k + 1, n - 1)] - zs[k]) * (q - k)
    vin = sum(vol_in_region(*a) for a in atoms)
    phi_in = vin / (math.pi * RIN**2 * (Z1 - Z0))
    npp, cnt = contacts(atoms)
    nw = sum(1 for a in atoms if a[2] < a[3]) + sum(1 for a in atoms if math.hypot(a[0], a[1]) > RCYL - a[3])
    inner = [i for i, a in enumerate(atoms) if math.hypot(a[0], a[1]) <= RIN and Z0 <= a[2] <= Z1]
    return dict(N=n, phi_interior=phi_in, phi_bulk=vp / (math.pi * RCYL**2 * htop), H_top=htop, H_95=h95,
                H_mean=sum(zs) / n, Z_pp=2.0 * npp / n, Z_pp_interior=sum(cnt[i] for i in inner) / max(1, len(inner)),
                Z_with_walls=(2.0 * npp + nw) / n, n_interior=len(inner))

def parse_log(fn):
    txt = open(fn, errors='replace').read()
    loops = [(float(a), int(b), int(c)) for a, b, c in re.findall(r'Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms', txt)]
    neigh = [float(x) for x in re.findall(r'Ave neighs/atom = ([0-9.eE+-]+)', txt)]
    ke = []
    for m in re.finditer(r'^\s*(\d+)\s+(\d+)\s+([0-9.eE+-]+)\s*$', txt, re.M):
        ke.append((int(m.group(1)), float(m.group(3))))
    return loops, neigh, ke

def main():
    work, outdir = sys.argv[1], sys.argv[2]
    runs = []
    for fn in sorted(glob.glob(os.path.join(work, 'final_*.dump'))):
        name = os.path.basename(fn)[len('final_'):-len('.dump')]
        peer, tag = name.split('_', 1)
        m = re.match(r'N(\d+)_s(\d+)', tag); N, seed = int(m.group(1)), int(m.group(2))
        frames = read_dump(fn)
        if not frames or frames[-1][0] != 60000:
            print('settle_cylinder: %s incomplete (skipped)' % name); continue
        loops, neigh, ke = parse_log(os.path.join(work, 'log_%s_%s.txt' % (peer, tag)))
        s = stats(frames[-1][1]); s0 = stats(frames[0][1]) if N < 10000 else None
        kefall = [k for st, k in ke if st == 40000]; keend = [k for st, k in ke if st == 60000]
        runs.append(dict(peer=peer, N=N, seed=seed, s=s, s40=s0, loops=loops, neigh=neigh,
                         ke40=kefall[-1] if kefall else float('nan'), ke60=keend[-1] if keend else float('nan')))
        print('settle_cylinder: %s done' % name)
    if not runs:
        print('settle_cylinder: no peer output (skipped)'); return
    keys = ['phi_interior', 'phi_bulk', 'H_top', 'H_95', 'H_mean', 'Z_pp', 'Z_pp_interior', 'Z_with_walls']
    with open(os.path.join(outdir, 'settle_stats.csv'), 'w') as f:
        f.write('peer,N,seed,N_final,' + ','.join(keys) + ',n_interior,ke_step40000_J,ke_step60000_J,phi_interior_step40000,H_top_step40000,neighbours_per_particle_fall,neighbours_per_particle_settled\n')
        for r in runs:
            s = r['s']; s40 = r['s40']
            f.write('%s,%d,%d,%d,' % (r['peer'], r['N'], r['seed'], s['N']) + ','.join('%.6f' % s[k] if k.startswith(('phi', 'Z')) else '%.6e' % s[k] for k in keys)
                    + ',%d,%.6e,%.6e,%s,%s,%s,%s\n' % (s['n_interior'], r['ke40'], r['ke60'],
                      '%.6f' % s40['phi_interior'] if s40 else '', '%.6e' % s40['H_top'] if s40 else '',
                      '%.4f' % r['neigh'][0] if r['neigh'] else '', '%.4f' % r['neigh'][-1] if r['neigh'] else ''))
    with open(os.path.join(outdir, 'settle_summary.csv'), 'w') as f:
        f.write('peer,N,n_seeds,quantity,mean,std\n')
        for peer in sorted(set(r['peer'] for r in runs)):
            for N in sorted(set(r['N'] for r in runs)):
                sel = [r for r in runs if r['peer'] == peer and r['N'] == N]
                if not sel: continue
                for k in keys:
                    v = [r['s'][k] for r in sel]; mu = sum(v) / len(v)
                    sd = math.sqrt(sum((x - mu)**2 for x in v) / (len(v) - 1)) if len(v) > 1 else float('nan')
                    f.write('%s,%d,%d,%s,%.6e,%.3e\n' % (peer, N, len(v), k, mu, sd))
    with open(os.path.join(outdir, 'throughput.csv'), 'w') as f:
        f.write('peer,version,N,phase,steps,wall_s,particle_steps_per_s,neighbours_per_particle,seed,note\n')
        for r in runs:
            for ph, idx in (('falling', 0), ('settled', 1)):
                if len(r['loops']) <= idx: continue
                wall, steps, natoms = r['loops'][idx]
                nb = r['neigh'][idx] if len(r['neigh']) > idx else float('nan')
                f.write('%s,%s,%d,%s,%d,%.3f,%.4e,%.4f,%d,%s\n' % (r['peer'], VERSIONS.get(r['peer'], '?'), natoms, ph, steps, wall,
                        natoms * steps / wall, nb, r['seed'], NOTE))
    for fn in ('settle_stats.csv', 'settle_summary.csv', 'throughput.csv'):
        print(open(os.path.join(outdir, fn)).read())

if __name__ == '__main__':
    main()
