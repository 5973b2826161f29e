#!/usr/bin/env python3
"""Numerical checks of the peers' contact conventions (standard library only).
Usage: run_conventions.py WORKDIR OUTDIR  -> OUTDIR/conventions_measured.csv
Static overlap of a sphere (R = 1 mm, rho = 2500, E = 1e9, nu = 0.25) resting on a plane or on a fixed sphere under
g = 9.81 gives E*_measured = m g / (4/3 sqrt(R*) h^1.5); the period T of the small tangential oscillation of the
resting sphere (rolling allowed: effective mass m/(1 + m R^2/I) = m/3.5) gives k_t = (2 pi/T)^2 m / 3.5, reported
as k_t/sqrt(R h) (= 8 G* for Mindlin/LIGGGHTS)."""
import math, os, re, shutil, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
R = 1e-3; RHO = 2500.0; G = 9.81; M = 4 / 3 * math.pi * R**3 * RHO

def have(exe):
    return shutil.which(exe) is not None

def run(cmd, cwd):
    return subprocess.run(['nice', '-n', '10'] + cmd, cwd=cwd, capture_output=True, text=True).stdout

def last_z(out, step):
    m = re.findall(r'^\s*%d\s+([0-9.eE+-]+)\s*$' % step, out, re.M)
    return float(m[-1]) if m else float('nan')

def estar(h, rs):
    return M * G / (4 / 3 * math.sqrt(rs) * h**1.5)

def period(fn):
    rows = [list(map(float, l.split())) for l in open(fn) if l.strip() and not l.startswith('#')]
    t = [r[0] for r in rows]; vx = [r[2] for r in rows]; z = sum(r[1] for r in rows) / len(rows)
    mean = sum(vx) / len(vx); d = [v - mean for v in vx]; cr = []
    for i in range(1, len(d)):
        if d[i - 1] < 0 <= d[i]:
            cr.append(t[i - 1] + (t[i] - t[i - 1]) * (-d[i - 1]) / (d[i] - d[i - 1]))
    return (cr[-1] - cr[0]) / (len(cr) - 1), R - z

def main():
    work, outdir = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    for f in os.listdir(HERE):
        if f.endswith(('.in', '.py')):
            shutil.copy(os.path.join(HERE, f), work)
    E, NU = 1e9, 0.25
    rows = []
    def add(peer, case, wall_input, measured, formula, predicted):
        rows.append((peer, case, wall_input, measured, formula, predicted, measured / predicted - 1))
    if have('liggghts'):
        for wt, ew, nuw in (('1', '1e9', '0.25'), ('2', '1e12', '0.25'), ('2', '1e9', '0.45')):
            out = run(['liggghts', '-echo', 'none', '-log', 'none', '-var', 'WT', wt, '-var', 'EW', ew, '-var', 'NUW', nuw,
                       '-in', 'liggghts_static_wall.in'], work)
            h = R - last_z(out, 200000); ew_, nuw_ = float(ew), float(nuw)
            if wt == '1': ew_, nuw_ = E, NU
            add('liggghts', 'static sphere on zplane, wall type %s' % wt, 'E_w=%g nu_w=%g' % (ew_, nuw_), estar(h, R),
                'E* = 1/((1-nu^2)/E + (1-nu_w^2)/E_w), R* = R', 1 / ((1 - NU**2) / E + (1 - nuw_**2) / ew_))
        out = run(['liggghts', '-echo', 'none', '-log', 'none', '-in', 'liggghts_static_pair.in'], work)
        h = 2 * R - last_z(out, 300000)
        add('liggghts', 'static sphere on fixed sphere', '-', estar(h, R / 2), 'E* = E/(2(1-nu^2)), R* = R/2', E / (2 * (1 - NU**2)))
        run(['liggghts', '-echo', 'none', '-log', 'none', '-in', 'liggghts_tangential_wall.in'], work)
        T, h = period(os.path.join(work, 'liggghts_tan.txt'))
        kt = (2 * math.pi / T)**2 * M / 3.5
        add('liggghts', 'tangential oscillation on zplane (tangential_damping off)', 'type 1', kt / math.sqrt(R * h),
            'k_t/sqrt(R h) = 8 G*, G* = E/(4(2-nu)(1+nu))', 8 * E / (4 * (2 - NU) * (1 + NU)))
    else:
        print('conventions: liggghts not installed, skipped')
    if have('lmp'):
        for ew, nuw in (('1e9', '0.25'), ('1e12', '0.25'), ('1e9', '0.45'), ('2e9', '0.0')):
            out = run(['lmp', '-log', 'none', '-var', 'EW', ew, '-var', 'NUW', nuw, '-in', 'lammps_static_wall.in'], work)
            h = R - last_z(out, 200000)
            add('lammps', 'static sphere on fix wall/gran granular zplane', 'hertz/material E_w=%s nu_w=%s' % (ew, nuw), estar(h, R),
                'E* = E_w/(2(1-nu_w)) (particle E, nu ignored)', float(ew) / (2 * (1 - float(nuw))))
        out = run(['lmp', '-log', 'none', '-in', 'lammps_static_pair.in'], work)
        h = 2 * R - last_z(out, 300000)
        add('lammps', 'static sphere on frozen sphere (pair granular)', '-', estar(h, R / 2), 'E* = E/(2(1-nu^2)), R* = R/2', E / (2 * (1 - NU**2)))
        for nuw, kt_in in (('0.25', 'NULL'), ('0.45', 'NULL'), ('0.25', '9.142857142857143e8')):
            run(['lmp', '-log', 'none', '-var', 'KT', kt_in, '-var', 'NUW', nuw, '-in', 'lammps_tangential_wall.in'], work)
            T, h = period(os.path.join(work, 'lammps_tan_%s_%s.txt' % (nuw, kt_in)))
            kt = (2 * math.pi / T)**2 * M / 3.5
            if kt_in == 'NULL':
                add('lammps', 'tangential oscillation on wall, mindlin NULL', 'E_w=8e8 nu_w=%s' % nuw, kt / math.sqrt(R * h),
                    'k_t/a = E_w(2-nu_w)(1+nu_w)/4 (NOT 8G*)', 8e8 * (2 - float(nuw)) * (1 + float(nuw)) / 4)
            else:
                add('lammps', 'tangential oscillation on wall, mindlin k_t given', 'k_t=%s' % kt_in, kt / math.sqrt(R * h),
                    'k_t/a = given value', float(kt_in))
    else:
        print('conventions: lmp not installed, skipped')
    if have('yade'):
        out = subprocess.run(['nice', '-n', '10', 'yade', '-n', '-x', 'yade_static_wall.py'], cwd=work, capture_output=True, text=True).stdout
        m = re.search(r'RESULT z=\S+ h=(\S+) kno=(\S+) kso=(\S+)', out)
        if m:
            h, kno, kso = float(m.group(1)), float(m.group(2)), float(m.group(3))
            add('yade', 'static sphere on Wall (MindlinPhys)', 'same FrictMat', estar(h, R / 2), 'E* = E/(2(1-nu^2)) with R* = R/2 (refR1 = refR2 = R)', E / (2 * (1 - NU**2)))
            add('yade', 'kno of that contact', '-', kno, 'kno = 4/3 E* sqrt(R/2)', 4 / 3 * E / (2 * (1 - NU**2)) * math.sqrt(R / 2))
            add('yade', 'kso of that contact', '-', kso, 'kso = 8 G* sqrt(R/2) (coefficient of sqrt(h))', 8 * E / (4 * (2 - NU) * (1 + NU)) * math.sqrt(R / 2))
    else:
        print('conventions: yade not installed, skipped')
    with open(os.path.join(outdir, 'conventions_measured.csv'), 'w') as f:
        f.write('peer,case,wall_input,measured,formula,predicted,rel_diff\n')
        for r in rows:
            f.write('%s,"%s","%s",%.9e,"%s",%.9e,%.2e\n' % r)
    print(open(os.path.join(outdir, 'conventions_measured.csv')).read())

if __name__ == '__main__':
    main()
