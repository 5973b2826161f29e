#!/usr/bin/env python3
"""compression post-processing (standard library only).
Usage: postprocess.py WORKDIR OUTDIR -- reads WORKDIR/compression_raw.txt and WORKDIR/packing_seed1.csv,
writes OUTDIR/series.csv (every 1000 steps) and OUTDIR/e_p.csv (one row per pressure level)."""
import math, os, sys

RC = 0.01; A = math.pi * RC**2
LEVELS = [1.0e3, 2.0e3, 5.0e3, 1.0e4, 2.0e4, 5.0e4, 1.0e5]
T_POUR = 0.2; T_HOLD = 0.05      # s (200000 and 50000 steps of 1e-6 s)

def main():
    work, outdir = sys.argv[1], sys.argv[2]
    raw = os.path.join(work, 'compression_raw.txt')
    if not os.path.exists(raw):
        print('compression: no peer output (skipped)'); return
    parts = [l.strip().split(',') for l in open(os.path.join(work, 'packing_seed1.csv'))][1:]
    vsol = sum(4.0 / 3.0 * math.pi * float(p[3])**3 for p in parts)
    rows = [[float(x) for x in l.split()] for l in open(raw) if l.strip() and not l.startswith('#')]
    def derived(r):
        t, zp, fzp, ffl, fcy, ke = r
        sv = fzp / A                       # vertical stress on the piston (force of the particles on the plate, +z)
        sf = ffl / A                       # vertical stress on the floor (includes the packing's weight)
        sh = fcy / (2 * math.pi * RC * zp) # mean radial stress on the cylinder between floor and piston
        p = (sv + 2 * sh) / 3.0
        e = (A * zp - vsol) / vsol
        return t, zp, fzp, ffl, fcy, ke, sv, sf, sh, p, e
    with open(os.path.join(outdir, 'series.csv'), 'w') as f:
        f.write('t_s,z_piston_m,F_piston_N,F_floor_N,F_cyl_radial_N,KE_J,sigma_v_piston_Pa,sigma_v_floor_Pa,sigma_h_Pa,p_Pa,e\n')
        for r in rows[1::2]:          # every 1000 steps (<= 500 rows); e_p.csv uses every 500 steps
            f.write(','.join('%.9e' % x for x in derived(r)) + '\n')
    with open(os.path.join(outdir, 'e_p.csv'), 'w') as f:
        f.write('p_target_Pa,sigma_v_piston_Pa,sigma_v_floor_Pa,sigma_h_Pa,p_Pa,K0_sigma_h_over_sigma_v,z_piston_m,e,KE_J,sigma_v_rel_std,n_samples,converged\n')
        for k, pt in enumerate(LEVELS):
            t1 = T_POUR + (k + 1) * T_HOLD; t0 = t1 - T_HOLD / 3.0
            sel = [derived(r) for r in rows if t0 - 1e-9 <= r[0] <= t1 + 1e-9]
            if not sel: continue
            avg = [sum(s[i] for s in sel) / len(sel) for i in range(11)]
            sd = math.sqrt(sum((s[6] - avg[6])**2 for s in sel) / max(1, len(sel) - 1))
            conv = abs(avg[6] / pt - 1) < 0.02 and sd / abs(avg[6]) < 0.02
            f.write('%.6g,%.6e,%.6e,%.6e,%.6e,%.6f,%.9e,%.6f,%.3e,%.2e,%d,%d\n' % (pt, avg[6], avg[7], avg[8], avg[9], avg[8] / avg[6],
                    avg[1], avg[10], avg[5], sd / abs(avg[6]) if avg[6] else float('nan'), len(sel), conv))
    print('V_solid = %.9e m^3' % vsol)
    print(open(os.path.join(outdir, 'e_p.csv')).read())

if __name__ == '__main__':
    main()
