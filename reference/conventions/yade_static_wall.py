# Convention check (YADE 2023.02a): static overlap of a sphere on a Wall with MindlinPhys; prints h, kno, kso.
from yade import utils
import math
E=1e9; nu=0.25; rho=2500; R=1e-3
mat=O.materials.append(FrictMat(young=E,poisson=nu,density=rho,frictionAngle=math.atan(0.5)))  # wall and sphere: same material
O.bodies.append(utils.wall(0,axis=2,sense=1,material=mat))
s=O.bodies.append(utils.sphere((0,0,R+2e-8),R,material=mat))
O.engines=[ForceResetter(),
 InsertionSortCollider([Bo1_Sphere_Aabb(),Bo1_Wall_Aabb()]),
 InteractionLoop([Ig2_Sphere_Sphere_ScGeom(),Ig2_Wall_Sphere_ScGeom()],
   [Ip2_FrictMat_FrictMat_MindlinPhys(en=MatchMaker(algo='val',val=0.1),es=MatchMaker(algo='val',val=0.1))],
   [Law2_ScGeom_MindlinPhys_Mindlin()]),
 NewtonIntegrator(gravity=(0,0,-9.81),damping=0.0)]
O.dt=1e-7
O.run(300000,True)
b=O.bodies[s]
i=O.interactions[0,s]
print("RESULT z=%.16g h=%.16g kno=%.10g kso=%.10g R*? Fn=%.10g"%(b.state.pos[2],R-b.state.pos[2],i.phys.kno,i.phys.kso,i.phys.normalForce.norm()))
print("refR1 refR2", i.geom.refR1, i.geom.refR2, "penetrationDepth", i.geom.penetrationDepth)
