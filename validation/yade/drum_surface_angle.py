# YADE 2023.02a reference: dynamic free-surface angle of the dry mm-scale bench drum of
# benches/peers/ (runs/bench-liggghts.toml; 48-sided facet prism, D = 44 mm, L = 36 mm,
# Fr = 0.5, 5000 spheres of 1/3/5 mm, k_n = 1000 N/m, k_t = 800 N/m, mu = 0.5, per-class
# damping in series).
#
# Regenerate (one seed per run, from the repository root):
#   DRUM_SEED=1 yade -n -j1 -x validation/yade/drum_surface_angle.py
#   DRUM_SEED=2 yade -n -j1 -x validation/yade/drum_surface_angle.py
#   DRUM_SEED=3 yade -n -j1 -x validation/yade/drum_surface_angle.py
# Each writes validation/reference/yade/drum_surface_angle_seed<S>.csv: one row per snapshot
# (every 0.02 s of rotation), columns rotation, time_s, beta_deg, fill.
#
# The parameters are those of benches/peers/liggghts/drum_params.py, written out here;
# the particles are placed as benches/peers/liggghts/make_particles.py places them, with
# the placement seed as the one thing varied; the angle is measured as in
# benches/peers/liggghts/surface_angle.py and in drum's observe::surface (|z| < L/6,
# 2 mm bins in x, highest sphere top per bin, least-squares line over |x| < 0.6 R).
# The script reads no other file. Its set-up follows the bench set's YADE deck
# (yade_drum.py), which is not in this repository.
import math, os, time
import numpy as np
from yade import geom, utils

SEED = int(os.environ.get('DRUM_SEED', '1'))
ROTATIONS = float(os.environ.get('DRUM_ROT', '3.0'))
OUT = os.environ.get('DRUM_OUT', os.path.join('validation', 'reference', 'yade'))
os.makedirs(OUT, exist_ok=True)

D = 0.044; R = D / 2; L = 0.036; NSEG = 48; G = 9.81; FR = 0.5
OMEGA = math.sqrt(2 * G * FR / D); T_ROT = 2 * math.pi / OMEGA
N = 5000; RHO = 3500.0; DIAMS = [1e-3, 3e-3, 5e-3]
W = [1.0 / d ** 3 for d in DIAMS]
COUNTS = [int(round(N * w / sum(W))) for w in W]; COUNTS[0] += N - sum(COUNTS)
MASSES = [RHO * math.pi / 6 * d ** 3 for d in DIAMS]
V_SOLID = sum(n * math.pi / 6 * d ** 3 for n, d in zip(COUNTS, DIAMS))
KN = 1000.0; KT = 800.0; MU = 0.5; E_REST = 0.1
ZETA = -math.log(E_REST) / math.sqrt(math.pi ** 2 + math.log(E_REST) ** 2)
C_CLASS = [2 * ZETA * math.sqrt(2 * KN * m) for m in MASSES]
DT = 4.7e-6; T_SETTLE = 0.15; SNAP_EVERY = 0.02


def segment_area(h, r):
    return r * r * math.acos((r - h) / r) - (r - h) * math.sqrt(max(0.0, 2 * r * h - h * h))


def place_particles():
    """make_particles.py's random sequential placement, seeded by DRUM_SEED."""
    rng = np.random.RandomState(SEED)
    phi_ins, gap = 0.25, 0.2e-3
    r_in = R * math.cos(math.pi / NSEG)
    a_needed = V_SOLID / phi_ins / (L - 2 * gap)
    lo, hi = 0.0, 2 * r_in
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if segment_area(mid, r_in) < a_needed: lo = mid
        else: hi = mid
    y_top = -r_in + 0.5 * (lo + hi)
    radii = []
    for c in (2, 1, 0):
        radii += [(c, 0.5 * DIAMS[c])] * COUNTS[c]
    pos = np.zeros((N, 3)); rad = np.zeros(N); out = []
    n = 0
    for c, r in radii:
        while True:
            rmax = r_in - r - gap
            x, y = rng.uniform(-rmax, rmax, 2)
            if x * x + y * y > rmax * rmax or y + r > y_top: continue
            z = rng.uniform(-(L / 2 - r - gap), L / 2 - r - gap)
            p = np.array([x, y, z])
            if n and np.any(((pos[:n] - p) ** 2).sum(1) < (rad[:n] + r) ** 2): continue
            pos[n] = p; rad[n] = r; n += 1; out.append((c, p, r))
            break
    return out


def surface_angle():
    x, top, z = [], [], []
    for b in O.bodies:
        if not isinstance(b.shape, Sphere): continue
        p = b.state.pos
        if abs(p[2]) < L / 6:
            x.append(p[0]); top.append(p[1] + b.shape.radius)
    x = np.array(x); top = np.array(top)
    edges = np.arange(-R, R + 1e-3, 2e-3)
    xc, yc = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (x >= a) & (x < b)
        if m.any() and abs(0.5 * (a + b)) < 0.6 * R:
            xc.append(0.5 * (a + b)); yc.append(top[m].max())
    slope, icpt = np.polyfit(xc, yc, 1)
    return math.degrees(math.atan(slope)), 2 * (icpt + R) / D


frict = math.atan(MU)
# ViscElMat combines kn, ks and cn of the two materials in series: give materials 2 k_n, 2 k_t.
mats = [O.materials.append(ViscElMat(kn=2 * KN, ks=2 * KT, cn=C_CLASS[c], cs=0.0, frictionAngle=frict,
                                     density=RHO)) for c in range(3)]
wall = O.materials.append(ViscElMat(kn=2 * KN, ks=2 * KT, cn=0.0, cs=0.0, frictionAngle=frict, density=RHO))
fids = O.bodies.append(geom.facetCylinder(center=(0, 0, 0), radius=R, height=L, segmentsNumber=NSEG,
                                          wallMask=7, material=wall))
for c, p, r in place_particles():
    O.bodies.append(utils.sphere(tuple(p), r, material=mats[c]))
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()],
                    [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
    RotationEngine(ids=fids, rotationAxis=(0, 0, 1), rotateAroundZero=True, zeroPoint=(0, 0, 0),
                   angularVelocity=0.0, label='rot'),
    NewtonIntegrator(damping=0.0, gravity=(0, -G, 0)),
]
O.dt = DT
t0 = time.time()
O.run(int(round(T_SETTLE / DT)), True)
rot.angularVelocity = OMEGA
t_rot0 = O.time
snap = int(round(SNAP_EVERY / DT))
rows = []
while (O.time - t_rot0) / T_ROT < ROTATIONS - 1e-9:
    O.run(snap, True)
    beta, fill = surface_angle()
    rows.append(((O.time - t_rot0) / T_ROT, O.time - t_rot0, beta, fill))
    print('seed %d rotation %.3f beta %.2f fill %.3f wall %.0f s' % (SEED, rows[-1][0], beta, fill, time.time() - t0),
          flush=True)
fn = os.path.join(OUT, 'drum_surface_angle_seed%d.csv' % SEED)
with open(fn + '.tmp', 'w') as f:
    f.write('# dynamic free-surface angle of the dry bench drum in YADE, one row per 0.02 s snapshot\n')
    f.write('# generated by: DRUM_SEED=%d yade -n -j1 -x validation/yade/drum_surface_angle.py   (YADE %s)\n'
            % (SEED, version))
    f.write('# parameters: seed=%d N=%d dt=%g omega=%.6f rotations=%g t_settle=%g snap_every=%g\n'
            % (SEED, N, DT, OMEGA, ROTATIONS, T_SETTLE, SNAP_EVERY))
    f.write('rotation,time_s,beta_deg,fill\n')
    for r in rows:
        f.write('%.5f,%.6f,%.4f,%.4f\n' % r)
os.replace(fn + '.tmp', fn)
print('wrote', fn)
import sys; sys.exit(0)
