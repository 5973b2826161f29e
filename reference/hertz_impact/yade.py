# granudem reference scene hertz_impact -- YADE 2023.02a script (run: yade -n -x yade.py)
# Elastic Hertz (Law2_ScGeom_MindlinPhys_Mindlin, en = 1, no friction, no gravity).
# YADE's Wall contact uses refR1 = refR2 = R, i.e. R* = R/2 (measured, ../CONVENTIONS.md),
# and kno = 4/3 E* sqrt(R*), E* = Ea Eb/((1-nua^2) Eb + (1-nub^2) Ea).
# To model a sphere on a plane of the same material (R* = R, E* = E/(2(1-nu^2))) the wall gets
# E_wall = E/(sqrt(2)-1): then E*_yade = sqrt(2) E/(2(1-nu^2)) and kno = 4/3 E* sqrt(R) exactly.
# (Overriding i.phys.kno from Python would miss the first contact step.)
from yade import utils
import math
E = 1.0e9; nu = 0.25; rho = 2500.0; R = 1.0e-3; v0 = 1.0
Estar = E / (2.0 * (1.0 - nu * nu))
kno = 4.0 / 3.0 * Estar * math.sqrt(R)
mat = O.materials.append(FrictMat(young=E, poisson=nu, density=rho, frictionAngle=0.0))
wmat = O.materials.append(FrictMat(young=E / (math.sqrt(2.0) - 1.0), poisson=nu, density=rho, frictionAngle=0.0))
O.bodies.append(utils.wall(0.0, axis=2, sense=1, material=wmat))
sid = O.bodies.append(utils.sphere((0.0, 0.0, R + 2.0e-6), R, material=mat))
O.bodies[sid].state.vel = Vector3(0.0, 0.0, -v0)
out = open('yade_raw.txt', 'w')
out.write('# t z vz overlap fn\n')
def record():
    b = O.bodies[sid]
    h = 0.0; fn = 0.0
    i = O.interactions[0, sid] if O.interactions.has(0, sid) else None
    if i is not None and i.isReal:
        assert abs(i.phys.kno / kno - 1.0) < 1e-12, (i.phys.kno, kno)
        h = i.geom.penetrationDepth
        fn = i.phys.normalForce.norm()
    # PyRunner runs before NewtonIntegrator: pos = x(n), vel = v(n-1/2) (leapfrog),
    # overlap and force are those computed at x(n), t = O.time = n*dt
    out.write('%.17g %.17g %.17g %.17g %.17g\n' % (O.time, b.state.pos[2], b.state.vel[2], h, fn))
O.engines = [ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_MindlinPhys(en=MatchMaker(algo='val', val=1.0), es=MatchMaker(algo='val', val=1.0))],
                    [Law2_ScGeom_MindlinPhys_Mindlin()]),
    PyRunner(command='record()', iterPeriod=1),
    NewtonIntegrator(gravity=(0, 0, 0), damping=0.0)]
O.dt = 1.0e-7
O.run(501, True)
out.close()
