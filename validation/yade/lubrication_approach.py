# YADE reference: driven head-on approach of two equal spheres in a viscous fluid with
# YADE's Law2_ScGeom_ImplicitLubricationPhys (Ip2_FrictMat_FrictMat_LubricationPhys),
# normal lubrication only (tangential, twist and rolling lubrication switched off).
#
# Run from the repository root:  yade -n -x validation/yade/lubrication_approach.py
# Writes validation/reference/yade/lubrication_equal.csv (series, every 100 steps) and prints
# the max relative difference from the closed form 3/2 pi eta a^2 v / gap (gap >= 5e-8 m).
#
# What YADE does (pkg/dem/Lubrication.cpp): a = (R1+R2)/2, nu_n = pi eta a^2, and it
# integrates (3/2) nu_n du/dt / u = k_n (u_n - u) (resolution=0: theta-method, exact root
# of the quadratic, sub-stepping), u = internal gap, u_n = geometric gap, force
# k_n (u_n - u) = 3/2 pi eta a^2 (du/dt) / u: no regularisation length, it diverges as u->0.
# Asperity contact only for u < 2 eps a (= 1e-9 m here, below the recorded range).
# k_n = 2 E1 R1 E2 R2/(E1 R1 + E2 R2) = E R comes from the FrictMat Young modulus; we make
# it stiff so that u equals the geometric gap to ~1e-5 relative.
import math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))   # YADE's __file__ is its launcher
from common import gap_and_speed, start, two_spheres, write_series

SCRIPT = 'validation/yade/lubrication_approach.py'

RHO = 3500.0            # kg/m^3
ETA = 1e-3              # Pa s
R = 5e-6                # m
A = R                   # YADE's a = (R1+R2)/2
EPS = 1e-4              # roughness fraction: asperity contact when u < 2 eps a = 1e-9 m
YOUNG = 1e12            # Pa -> k_n = E R = 5e6 N/m
POISSON = 0.25          # only enters k_s (unused: tangential lubrication off)
V = 0.01                # m/s, driven approach speed
GAP0, GAP1 = 2e-6, 5e-9 # m, start and end gap
DT = 1e-9               # s
EVERY = 100             # record period [steps]
EF = 1.5                # aabbEnlargeFactor = interactionDetectionFactor


mat = O.materials.append(FrictMat(young=YOUNG, poisson=POISSON, frictionAngle=0, density=RHO))
b1, b2 = two_spheres(R, R, GAP0, mat, mat, V / 2, -V / 2, driven=True)   # driven approach

law = Law2_ScGeom_ImplicitLubricationPhys(resolution=0, activateTangencialLubrication=False,
                                          activateTwistLubrication=False, activateRollLubrication=False)
st = {'rows': [], 'u': [], 'kn': None}


def rec():
    gap, vn = gap_and_speed(b1, b2, 2 * R)
    i = O.interactions[b1, b2]                    # must exist over the whole range
    assert i.isReal
    n = i.geom.normal; p = i.phys
    flub = -p.normalLubricationForce.dot(n)      # YADE adds normalForce to body 1: repulsive = -F.n
    fcon = -p.normalContactForce.dot(n) + 0.0     # (+0.0: no '-0' in the file)
    assert abs(O.forces.f(b2)[0] - flub - fcon) <= 1e-9 * abs(flub + fcon) + 1e-25
    st['kn'] = p.kn
    st['rows'].append((O.time, gap, vn, fcon, 0.0, flub, 0))
    st['u'].append((gap, p.u, -i.geom.penetrationDepth))


start(Ip2_FrictMat_FrictMat_LubricationPhys(eta=ETA, eps=EPS), law, rec, DT, every=EVERY, ef=EF)
nsteps = int(round((GAP0 - GAP1) / (V * DT)))     # 199500
O.run(nsteps + 1, True)                            # rec() at iterations 0, 100, ..., nsteps
rows = st['rows']
assert abs(rows[-1][1] - GAP1) < 1e-15, rows[-1][1]

du = max(abs(u - g) for g, u, _ in st['u'])
durel = max(abs(u - g) / g for g, u, _ in st['u'])
dpen = max(abs(pg - g) for g, _, pg in st['u'])
# closed form, a = (R1+R2)/2, no regularisation
rel = [(abs(r[5] - 1.5 * math.pi * ETA * A * A * V / r[1]) / (1.5 * math.pi * ETA * A * A * V / r[1]), r[1])
       for r in rows]
dmax, gmax = max(x for x in rel if x[1] >= 5e-8)
dmax1, gmax1 = max(x for x in rel[1:] if x[1] >= 5e-8)   # without the first (initialisation) record
dall, gall = max(rel)
params = [('R1', R), ('R2', R), ('rho', RHO), ('eta', ETA), ('a', A), ('eps', EPS), ('young', YOUNG),
          ('poisson', POISSON), ('k_n', st['kn']), ('theta_method', law.theta), ('resolution', 0),
          ('v', V), ('gap0', GAP0), ('gap1', GAP1), ('dt', DT), ('record_every', EVERY),
          ('aabbEnlargeFactor', EF), ('interactionDetectionFactor', EF), ('gravity', 0)]
notes = ['YADE lubrication uses a = (R1+R2)/2 (not R1 R2/(R1+R2)) and NO regularisation length: '
         'F = 3/2 pi eta a^2 (du/dt)/u with u the internal gap',
         'internal gap u vs geometric gap: max |u - gap| = %.3e m, max |u - gap|/gap = %.3e '
         '(k_n = %.6g N/m from FrictMat young); |(-penetrationDepth) - gap| <= %.3e m' % (du, durel, st['kn'], dpen),
         'normal lubrication only (activateTangencial/Twist/RollLubrication=False), resolution=0 '
         '(iterative exact, theta-method theta=%g); asperity contact only for u < 2 eps a = %.3g m, '
         'never reached (f_contact = 0)' % (law.theta, 2 * EPS * A),
         'f_lubrication = -phys.normalLubricationForce . n (YADE applies +normalForce to body 1), positive repulsive']
write_series(SCRIPT, 'lubrication_equal', 'YADE Law2_ScGeom_ImplicitLubricationPhys, driven approach of equal '
             'spheres R=%g m at %g m/s in eta=%g Pa s, gap %g -> %g m' % (R, V, ETA, GAP0, GAP1), params, rows, notes)
print('rows=%d k_n=%g max|u-gap|=%.3e m (rel %.3e)' % (len(rows), st['kn'], du, durel))
print('max rel diff YADE vs 3/2 pi eta a^2 v/gap, gap>=5e-8: %.3e at gap %.4e; without first record: %.3e at gap %.4e;'
      ' whole range: %.3e at gap %.4e' % (dmax, gmax, dmax1, gmax1, dall, gall))
for r in rows[:2] + rows[-2:]:
    print('gap=%.4e  F_yade=%.6e  F_cf=%.6e' % (r[1], r[5], 1.5 * math.pi * ETA * A * A * V / r[1]))
sys.exit(0)
