#!/usr/bin/env python3
"""viscoelastic_sweep post-processing (standard library only).
Usage: postprocess.py RAW_RESULTS OUTDIR
RAW_RESULTS holds lines 'RESULT V0 ETA LD e r_final' printed by lammps.in.
Writes OUTDIR/restitution.csv with the LAMMPS e, the Pade approximant and an RK4 solution of the same ODE."""
import math, sys, os

R = 1.0e-3; RHO = 2500.0; E = 1.0e9; NU = 0.25
M = 4.0 / 3.0 * math.pi * R**3 * RHO
MS = M / 2.0                       # m_eff of two identical spheres
RS = R / 2.0                       # R*
ES = E / (2.0 * (1.0 - NU * NU))   # E*
K = 4.0 / 3.0 * ES * math.sqrt(RS)

def pade(vs):
    return ((1 + 1.07232 * vs + 0.574198 * vs**2 + 0.141552 * vs**3) /
            (1 + 1.07232 * vs + 1.72765 * vs**2 + 1.37842 * vs**3 + 1.19449 * vs**4 + 0.467273 * vs**5 + 0.235585 * vs**6))

def ode_e(v0, gamma, clamp, nstep=40000):
    """m* h'' = -(K h^1.5 + gamma m* sqrt(h) h'), h(0) = 0, h'(0) = v0. RK4. Ends when h < 0 (unclamped)
    or when the total force reaches 0 (clamped: the spheres separate at that instant)."""
    hmax = (15.0 * MS * v0**2 / (16.0 * ES * math.sqrt(RS)))**0.4
    dt = 3.3 * hmax / v0 / nstep
    def acc(h, u):
        hp = max(h, 0.0)
        f = K * hp**1.5 + gamma * MS * math.sqrt(hp) * u
        if clamp and f < 0.0:
            f = 0.0
        return -f / MS
    h, u, t = 0.0, v0, 0.0
    while True:
        k1h, k1u = u, acc(h, u)
        k2h, k2u = u + 0.5 * dt * k1u, acc(h + 0.5 * dt * k1h, u + 0.5 * dt * k1u)
        k3h, k3u = u + 0.5 * dt * k2u, acc(h + 0.5 * dt * k2h, u + 0.5 * dt * k2u)
        k4h, k4u = u + dt * k3u, acc(h + dt * k3h, u + dt * k3u)
        hn = h + dt / 6 * (k1h + 2 * k2h + 2 * k3h + k4h)
        un = u + dt / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
        t += dt
        if hn <= 0.0:
            # interpolate to h = 0; velocity there
            return -(u + (un - u) * h / (h - hn)) / v0
        if clamp and un < 0.0:
            hp = hn
            if K * hp**1.5 + gamma * MS * math.sqrt(hp) * un <= 0.0:
                return -un / v0
        h, u = hn, un

def main():
    raw, outdir = sys.argv[1], sys.argv[2]
    rows = []
    for line in open(raw):
        p = line.split()
        if not p or p[0] != 'RESULT':
            continue
        v0, eta, ld, e, r = float(p[1]), float(p[2]), int(p[3]), float(p[4]), float(p[5])
        gamma = eta * math.sqrt(RS)
        beta = gamma * (MS / K)**0.6
        vs = math.sqrt(beta) * v0**0.1
        rows.append((v0, eta, ld, gamma, beta, vs, e, pade(vs), ode_e(v0, gamma, bool(ld)), r))
    rows.sort(key=lambda r: (r[1], r[2], r[0]))
    with open(os.path.join(outdir, 'restitution.csv'), 'w') as f:
        f.write('v0_m_per_s,eta0_per_m_s,limit_damping,gamma_n,beta,v_star,e_lammps,e_pade,e_ode_rk4,e_lammps_minus_pade,e_lammps_minus_ode,r_final_m\n')
        for r in rows:
            f.write('%.6g,%.4g,%d,%.6e,%.6f,%.6f,%.9f,%.9f,%.9f,%.3e,%.3e,%.6e\n' % (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[6] - r[7], r[6] - r[8], r[9]))
    print(open(os.path.join(outdir, 'restitution.csv')).read())

if __name__ == '__main__':
    main()
