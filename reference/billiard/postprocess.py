#!/usr/bin/env python3
"""billiard post-processing (standard library only).
Usage: postprocess.py WORKDIR OUTDIR -- reads WORKDIR/*_raw.txt, writes OUTDIR/<run>.csv and summary.csv"""
import math, os, sys, glob

R = 5.0e-3; RHO = 2500.0; G = 9.81; MU = 0.3; MUR = 0.05; V0 = 1.0; W0 = -600.0
U0 = V0 - R * W0                       # contact-point slip velocity at t = 0 (+4 m/s)

def closed_form(mur):
    """Rigid sphere, I = 2/5 m R^2. mur = 0: classic draw shot. mur > 0: LIGGGHTS 3.8.0 cdt, whose torque
    mur*R*Fn opposes omega also while sliding (so it shortens the slide), then decelerates rolling at 5/7 mur g."""
    t1 = U0 / (G * (3.5 * MU + 2.5 * mur))
    v1 = V0 - MU * G * t1
    x1 = V0 * t1 - 0.5 * MU * G * t1**2
    if mur == 0.0:
        return dict(t_slide_end=t1, v_roll=v1, t_stop=float('inf'), x_stop=float('nan'))
    a = 5.0 / 7.0 * mur * G
    return dict(t_slide_end=t1, v_roll=v1, t_stop=t1 + abs(v1) / a, x_stop=x1 + v1 * abs(v1) / (2 * a))

def read(fn):
    return [[float(x) for x in l.split()] for l in open(fn) if l.strip() and not l.startswith('#')]

def analyse(rows):
    # end of sliding: first sample where |vx - R*wy| < 1e-3 * U0 ; stop: first sample after that with |vx| < 1e-4
    t1 = v1 = None; ts = None
    for t, x, z, vx, vz, wy in rows:
        if t1 is None and abs(vx - R * wy) < 1e-3 * U0:
            t1, v1 = t, vx
        if t1 is not None and ts is None and abs(vx) < 1e-4:
            ts = t
    last = rows[-1]
    return dict(t_slide_end=t1, v_at_slide_end=v1, t_stop=ts, x_final=last[1], vx_final=last[3], wy_final=last[5])

def main():
    work, outdir = sys.argv[1], sys.argv[2]
    runs = sorted(glob.glob(os.path.join(work, '*_raw.txt')))
    if not runs:
        print('billiard: no peer output (skipped)'); return
    with open(os.path.join(outdir, 'summary.csv'), 'w') as s:
        s.write('source,t_slide_end_s,v_after_slide_m_per_s,t_stop_s,x_final_m,vx_final_m_per_s,omega_y_final_rad_per_s\n')
        for mur, name in ((0.0, 'closed_form_no_rolling'), (MUR, 'closed_form_cdt_liggghts')):
            c = closed_form(mur)
            s.write('%s,%.6f,%.6f,%s,%s,%.6f,%.6f\n' % (name, c['t_slide_end'], c['v_roll'],
                    'inf' if math.isinf(c['t_stop']) else '%.6f' % c['t_stop'],
                    'nan' if math.isnan(c['x_stop']) else '%.6f' % c['x_stop'],
                    c['v_roll'] if mur == 0 else 0.0, (c['v_roll'] / R) if mur == 0 else 0.0))
        for fn in runs:
            name = os.path.basename(fn)[:-len('_raw.txt')]
            rows = read(fn)
            with open(os.path.join(outdir, name + '.csv'), 'w') as f:
                f.write('t_s,x_m,z_m,vx_m_per_s,vz_m_per_s,omega_y_rad_per_s\n')
                for r in rows:
                    f.write('%.6f,%.12e,%.12e,%.12e,%.6e,%.12e\n' % tuple(r))
            a = analyse(rows)
            fmt = lambda v: 'nan' if v is None else '%.6f' % v
            s.write('%s,%s,%s,%s,%.9f,%.9e,%.9e\n' % (name, fmt(a['t_slide_end']), fmt(a['v_at_slide_end']),
                    fmt(a['t_stop']), a['x_final'], a['vx_final'], a['wy_final']))
    print(open(os.path.join(outdir, 'summary.csv')).read())

if __name__ == '__main__':
    main()
