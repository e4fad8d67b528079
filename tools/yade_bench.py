# Usage (Debian package yade, never needed by CI):
#   yade -j1 -n -x tools/yade_bench.py 20000
# then compare with: fe2dem bench dem --steps 20000
# YADE timing of the reference type-A cell under L = diag(0, -1) /s, dt = 1e-6 s,
# CohFrictMat fragile bonds, 2D (blocked out-of-plane DOFs), damping 0.2.
# Timing only: bonds are made by setCohesionNow on the pairs within 5 % of
# touching (1206 interactions against the reference's 1155 bonds), the shear
# history is not loaded, so the curve is not the reference one.
import time, math, sys
from yade import *
from yade import utils
import os
pack = os.path.join(os.path.dirname(os.path.abspath(sys.argv[0] if sys.argv[0].endswith('.py') else __file__)), '..', 'crates', 'dem', 'tests', 'data', 'yade-rve-A', 'packing.xyr')
cell = None; disks = []
for line in open(pack):
    line = line.split('#')[0].split()
    if not line: continue
    if line[0] == 'cell': cell = [float(v) for v in line[1:]]
    elif line[0] in ('thickness', 'bond', 'contact'): continue
    else: disks.append([float(v) for v in line])
O.periodic = True
Lz = 0.1
O.cell.hSize = Matrix3(cell[0], cell[1], 0, cell[2], cell[3], 0, 0, 0, Lz)
mat = O.materials.append(CohFrictMat(young=88e9, poisson=0.8, frictionAngle=math.radians(30), density=2650,
                                     normalCohesion=5e9, shearCohesion=5e9, isCohesive=True, fragile=True,
                                     momentRotationLaw=False))
for x, y, r in disks:
    b = utils.sphere((x, y, Lz / 2), r, material=mat)
    b.state.blockedDOFs = 'zXY'
    m = 2650 * 0.1 * math.pi * r * r
    b.state.mass = m
    b.state.inertia = Vector3(0.5 * m * r * r, 0.5 * m * r * r, 0.5 * m * r * r)
    O.bodies.append(b)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=1.05)]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.05)],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=0.2),
]
O.dt = 1e-6
O.cell.velGrad = Matrix3(0, 0, 0, 0, -1, 0, 0, 0, 0)
O.run(200, True)
n = int(sys.argv[-1]) if sys.argv[-1].isdigit() else 20000
t = time.time(); O.run(n, True); w = time.time() - t
print('interactions:', len([i for i in O.interactions if i.isReal]))
print('yade particle-steps/s: %.3e' % (len(disks) * n / w))
