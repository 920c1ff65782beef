# YADE reference: driven pull-off of two equal spheres with YADE's own capillary law,
# Law2_ScGeom_ViscElCapPhys_Basic (ViscElCapMat, Capillar=True), for the
# 'Willett_analytic' and 'Lambert' bridge models. Contact: linear spring k_n = 100 N/m,
# no damping, frictionless.
#
# Run from the repository root:  yade -n -x validation/yade/viscelcap_pulloff.py
# Writes validation/reference/yade/{willett,lambert}_equal.csv (series, every step) and
# {willett,lambert}_equal_scalars.csv.
#
# What YADE 2023.02a does (pkg/dem/ViscoelasticCapillarPM.cpp, checked at run time below):
#  * ViscElCapMat.Vb is the bridge volume PER CONTACT: Ip2 copies mat1.Vb (it throws if
#    mat1.Vb != mat2.Vb, no sum/average), so both materials get Vb = V_b.
#  * ViscElCapMat.theta is in DEGREES; the Ip2 converts it to radians (phys.theta).
#  * The bridge is created only in overlap (penetrationDepth >= 0); while overlapping the
#    law applies only the visco-elastic force, NO capillary force. For gap > 0 it applies
#    only the capillary force, until gap >= sCrit, where the interaction is deleted.
#  * Radius in the capillary laws and sCrit: R' = 2 R1 R2 / (R1 + R2).
#  * sCrit = (1 + theta/2) (V*^(1/3) + 0.1 V*^(2/3)) R', V* = Vb / R'^3 (Willett 2000 eq. 15).
#  * phys.normalForce = -F_cap * n with F_cap > 0 attractive, i.e. the force on body 2 is
#    -F_cap along the 1->2 normal; we record phys.normalForce . n (negative).
import math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))   # YADE's __file__ is its launcher
from common import gap_and_speed, real_interaction, run_until, start, two_spheres, write_csv, write_series

SCRIPT = 'validation/yade/viscelcap_pulloff.py'

RHO = 3500.0                  # kg/m^3
GAMMA = 0.072                 # N/m
THETA_DEG = 4.0               # YADE's ViscElCapMat.theta is in degrees
R = 5e-6                      # m, both spheres
VB = 0.09 * 4.0 / 3.0 * math.pi * R ** 3    # m^3, bridge volume per contact
KN_PAIR = 100.0               # N/m per contact (materials kn = 200, combined in series)
DT = 1e-7                     # s
V = 0.01                      # m/s, driven relative separation speed
GAP0 = -2e-9                  # m
EF = 2.0                      # aabbEnlargeFactor = interactionDetectionFactor


def run(name, captype):
    O.reset()
    mat = O.materials.append(ViscElCapMat(kn=2 * KN_PAIR, ks=0, cn=0, cs=0, frictionAngle=0, density=RHO,
                                          Capillar=True, CapillarType=captype, Vb=VB, gamma=GAMMA,
                                          theta=THETA_DEG, dcap=0))
    b1, b2 = two_spheres(R, R, GAP0, mat, mat, -V / 2, V / 2, driven=True)
    st = {'rows': [], 'phys': None, 'maxdev': 0.0}

    def step():
        gap, vn = gap_and_speed(b1, b2, 2 * R)
        fc = fcap = 0.0; bridge = 0
        i = real_interaction(b1, b2)
        if i is not None:
            p = i.phys
            if st['phys'] is None:                       # remember what YADE set up
                st['phys'] = dict(Vb=p.Vb, theta=p.theta, gamma=p.gamma, kn=p.kn, cn=p.cn, sCrit=p.sCrit)
                print('%s: phys.Vb=%.9e (V_b=%.9e) phys.theta=%.9e rad phys.kn=%g phys.cn=%g sCrit=%.9e'
                      % (name, p.Vb, VB, p.theta, p.kn, p.cn, p.sCrit))
            st['sCrit'] = p.sCrit
            f = p.normalForce.dot(i.geom.normal)          # force on body 2 along 1->2; repulsive > 0
            st['maxdev'] = max(st['maxdev'], abs(i.geom.penetrationDepth + gap))
            if i.geom.penetrationDepth >= 0:
                fc = f                                    # overlap: visco-elastic only
            elif p.liqBridgeActive:
                fcap = f                                  # separated with bridge: capillary only
            bridge = 1 if (p.liqBridgeCreated and (p.liqBridgeActive or i.geom.penetrationDepth >= 0)) else 0
        # YADE's resulting force on body 2 must equal what we record
        assert abs(O.forces.f(b2)[0] - fc - fcap) <= 1e-12 * max(1e-9, abs(fc + fcap)) + 1e-20
        st['rows'].append((O.time, gap, vn, fc, fcap, 0.0, bridge))

    start(Ip2_ViscElCapMat_ViscElCapMat_ViscElCapPhys(), Law2_ScGeom_ViscElCapPhys_Basic(), step, DT, ef=EF)
    rows = st['rows']
    # until bridge broken and gap > 1.2 sCrit
    run_until(100, lambda: rows[-1][6] == 0 and rows[-1][1] > 0 and rows[-1][1] > 1.2 * st['sCrit'])
    assert abs(st['phys']['Vb'] - VB) < 1e-12 * VB
    assert abs(st['phys']['kn'] - KN_PAIR) < 1e-9 * KN_PAIR
    alive = [r[1] for r in rows if r[6] == 1]
    rupt = max(alive)
    assert all(r[6] == 0 for r in rows if r[1] > rupt)     # no re-formation after rupture
    scrit = st['sCrit']
    Rp = 2 * R * R / (R + R)
    Vs = VB / Rp ** 3
    th = math.radians(THETA_DEG)
    scrit_formula = (1 + 0.5 * th) * (Vs ** (1 / 3.) + 0.1 * Vs ** (2 / 3.)) * Rp
    params = [('R1', R), ('R2', R), ('rho', RHO), ('gamma', GAMMA), ('theta_deg', THETA_DEG),
              ('theta_rad', th), ('V_b', VB), ('R_prime', Rp), ('k_n', KN_PAIR), ('c_n', 0), ('mu', 0),
              ('dcap', 0), ('v', V), ('gap0', GAP0), ('dt', DT), ('aabbEnlargeFactor', EF),
              ('interactionDetectionFactor', EF), ('gravity', 0)]
    notes = ['YADE Law2_ScGeom_ViscElCapPhys_Basic CapillarType=%s; YADE applies NO capillary force while '
             'the spheres overlap (the bridge is only created there; f_capillary=0 for gap<0), and only the '
             'capillary force (no spring) for gap>0' % captype,
             'radius used by YADE in the force and in sCrit: harmonic R\' = 2 R1 R2/(R1+R2) = %.9g m' % Rp,
             'ViscElCapMat.Vb is the per-contact bridge volume (both materials must have the same Vb; '
             'phys.Vb = mat.Vb = %.9e m^3 checked); ViscElCapMat.theta is in degrees (phys.theta = %.9g rad)'
             % (st['phys']['Vb'], st['phys']['theta']),
             'bridge=1 while YADE has the liquid bridge (liqBridgeCreated, in overlap or liqBridgeActive); '
             'it breaks when gap >= sCrit (interaction deleted), sCrit = %.9e m' % scrit,
             'v_n is YADE leapfrog velocity difference (exact for the driven motion)']
    write_series(SCRIPT, name, 'YADE ViscElCapMat %s capillary bridge, driven pull-off of equal spheres R=%g m '
                 'at %g m/s' % (captype, R, V), params, rows, notes)
    write_csv(SCRIPT, name + '_scalars', 'scalars of %s.csv' % name, params, 'quantity,value',
              [('rupture_gap_m', rupt), ('yade_scrit_m', scrit), ('yade_Vb_m3', st['phys']['Vb']),
               ('yade_theta_rad', st['phys']['theta']), ('scrit_formula_m', scrit_formula)], notes)
    print('%s: rupture_gap=%.9e sCrit=%.9e (formula %.9e) max|pen+gap|=%.3e steps=%d'
          % (name, rupt, scrit, scrit_formula, st['maxdev'], len(rows)))
    return rows


wil = run('willett_equal', 'Willett_analytic')
lam = run('lambert_equal', 'Lambert')

# cross-check YADE's capillary forces against the closed forms at a few gaps (printed only)
Rp, th = R, math.radians(THETA_DEG)
for rows, nm in ((wil, 'Willett'), (lam, 'Lambert')):
    dmax = 0.0
    for r in rows:
        s = r[1]
        if s <= 0 or r[6] == 0: continue
        if nm == 'Willett':
            sp = (s / 2) / math.sqrt(VB / Rp)
            f = 2 * math.pi * Rp * GAMMA * math.cos(th) / (1 + 2.1 * sp + 10 * sp * sp)
        else:
            dsp = s / 2 * (-1 + math.sqrt(1 + 2 * VB / (math.pi * Rp * s * s)))
            f = 2 * math.pi * Rp * GAMMA * math.cos(th) / (1 + s / (2 * dsp))
        dmax = max(dmax, abs(-r[4] - f) / f)
    print('%s: max rel. diff YADE vs closed form (gap>0, bridge alive) = %.3e' % (nm, dmax))
sys.exit(0)
