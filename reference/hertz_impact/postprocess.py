#!/usr/bin/env python3
"""hertz_impact post-processing (standard library only).
Usage: postprocess.py WORKDIR OUTDIR   -- reads WORKDIR/*_raw.txt, writes OUTDIR/<peer>.csv and summary.csv"""
import math, os, sys

R = 1.0e-3; E = 1.0e9; NU = 0.25; RHO = 2500.0; V0 = 1.0; DT = 1.0e-7
M = 4.0 / 3.0 * math.pi * R**3 * RHO
ESTAR = E / (2.0 * (1.0 - NU * NU))
HMAX = (15.0 * M * V0**2 / (16.0 * ESTAR * math.sqrt(R)))**0.4
TC = 2.9432 * HMAX / V0
FMAX = 4.0 / 3.0 * ESTAR * math.sqrt(R) * HMAX**1.5

def read(fn):
    rows = []
    for line in open(fn):
        if line.startswith('#') or not line.strip():
            continue
        rows.append([float(x) for x in line.split()])
    return rows

def load(peer, fn):
    out = []
    for r in read(fn):
        if peer == 'yade':
            t, z, vz, h, fn_ = r
        else:
            t, z, vz, fz = r
            h = max(R - z, 0.0); fn_ = fz
        out.append((t, z, vz, h, fn_))
    return out

def summary(rows):
    # contact start/end by linear interpolation of the sampled overlap R - z (both sign)
    hs = [R - r[1] for r in rows]; ts = [r[0] for r in rows]
    t0 = t1 = None
    for k in range(1, len(hs)):
        if hs[k - 1] <= 0.0 < hs[k] and t0 is None:
            t0 = ts[k - 1] + (ts[k] - ts[k - 1]) * (-hs[k - 1]) / (hs[k] - hs[k - 1])
        if hs[k - 1] > 0.0 >= hs[k] and t0 is not None:
            t1 = ts[k - 1] + (ts[k] - ts[k - 1]) * hs[k - 1] / (hs[k - 1] - hs[k])
    kmax = max(range(len(rows)), key=lambda k: rows[k][3])
    # parabola through the 3 samples around the peak
    if 0 < kmax < len(rows) - 1:
        a, b, c = rows[kmax - 1][3], rows[kmax][3], rows[kmax + 1][3]
        den = a - 2 * b + c
        hpk = b - (a - c)**2 / (8 * den) if den != 0 else b
    else:
        hpk = rows[kmax][3]
    fmax = max(r[4] for r in rows)
    vout = rows[-1][2]
    return dict(h_max=hpk, t_c=(t1 - t0) if (t0 is not None and t1 is not None) else float('nan'),
                f_max=fmax, v_out=vout, e=abs(vout) / V0)

def main():
    work, outdir = sys.argv[1], sys.argv[2]
    res = {}
    for peer in ('yade', 'liggghts', 'lammps'):
        fn = os.path.join(work, peer + '_raw.txt')
        if not os.path.exists(fn):
            print('hertz_impact: no output for', peer, '(skipped)'); continue
        rows = load(peer, fn)
        with open(os.path.join(outdir, peer + '.csv'), 'w') as f:
            f.write('t_s,z_m,vz_m_per_s,overlap_m,fn_N\n')
            for r in rows:
                f.write('%.9e,%.15e,%.12e,%.9e,%.9e\n' % r)
        res[peer] = summary(rows)
    with open(os.path.join(outdir, 'summary.csv'), 'w') as f:
        f.write('source,h_max_m,t_c_s,f_max_N,v_out_m_per_s,e,h_max_rel_err,t_c_rel_err\n')
        f.write('closed_form,%.9e,%.9e,%.9e,%.9e,1,0,0\n' % (HMAX, TC, FMAX, V0))
        for p, s in res.items():
            f.write('%s,%.9e,%.9e,%.9e,%.9e,%.9f,%.3e,%.3e\n' % (p, s['h_max'], s['t_c'], s['f_max'], s['v_out'], s['e'],
                    s['h_max'] / HMAX - 1, s['t_c'] / TC - 1))
    print(open(os.path.join(outdir, 'summary.csv')).read())

if __name__ == '__main__':
    main()
