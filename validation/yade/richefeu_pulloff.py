# YADE reference: driven pull-off of two spheres held by a Richefeu liquid bridge
# (Vo et al. 2019, eqs. 4-7). YADE has no Richefeu law, so the capillary force is
# computed here in a PyRunner and applied with O.forces.addF; the elastic contact is
# YADE's own ViscElMat linear spring (k_n = 100 N/m per contact, no damping, frictionless).
#
# Run from the repository root:  yade -n -x validation/yade/richefeu_pulloff.py
# Writes validation/reference/yade/richefeu_{equal,ratio3}.csv (series, every step) and
# richefeu_{equal,ratio3}_scalars.csv.
import math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))   # YADE's __file__ is its launcher
from common import gap_and_speed, real_interaction, start, two_spheres, write_csv, write_series

SCRIPT = 'validation/yade/richefeu_pulloff.py'

RHO = 3500.0                  # kg/m^3
GAMMA = 0.072                 # N/m, surface tension
THETA = math.radians(4.0)     # contact angle [rad]
KN_PAIR = 100.0               # N/m per contact; ViscElMat combines materials in series
DT = 1e-7                     # s
V = 0.01                      # m/s, relative separation speed (driven)
GAP0 = -2e-9                  # m, initial gap (overlap 2 nm)


def run(name, R1, R2):
    O.reset()
    R_small = min(R1, R2)
    VB = 0.09 * 4.0 / 3.0 * math.pi * R_small ** 3          # bridge volume [m^3]
    kappa = 2 * math.pi * GAMMA * math.cos(THETA)             # N/m
    Rg = math.sqrt(R1 * R2)                                   # geometric mean radius (force scale)
    Rp = 2 * R1 * R2 / (R1 + R2)                              # R' (harmonic), for lambda
    r = max(R1 / R2, R2 / R1)
    d_rupt = (1 + THETA / 2) * VB ** (1.0 / 3.0)              # rupture distance [m]
    lam = 0.9 * r ** -0.5 * math.sqrt(VB / Rp)                # decay length [m]
    f0 = kappa * Rg                                           # |force| at contact [N]

    # explicit-kn branch of ViscElMat needs kn, ks, cn, cs all finite; kn=200 -> 100 in series
    mat = O.materials.append(ViscElMat(kn=2 * KN_PAIR, ks=0, cn=0, cs=0, frictionAngle=0, density=RHO))
    b1, b2 = two_spheres(R1, R2, GAP0, mat, mat, -V / 2, V / 2, driven=True)   # kinematic, fixed velocities

    st = {'broken': False, 'rows': []}

    def step():
        gap, vn = gap_and_speed(b1, b2, R1, R2)
        if gap > d_rupt:
            st['broken'] = True                              # hysteresis: breaks for good
        fcap = 0.0
        if not st['broken']:
            fcap = -f0 if gap < 0 else -f0 * math.exp(-gap / lam)
            # fcap < 0 (attractive): pull sphere 1 towards +x, sphere 2 towards -x
            O.forces.addF(b1, Vector3(-fcap, 0, 0)); O.forces.addF(b2, Vector3(fcap, 0, 0))
        fc = 0.0
        i = real_interaction(b1, b2)
        if i is not None:
            fc = i.phys.normalForce.dot(i.geom.normal)        # force on sphere 2 along 1->2: repulsive > 0
            st['kn'] = i.phys.kn
        st['rows'].append((O.time, gap, vn, fc, fcap, 0.0, 0 if st['broken'] else 1))

    start(Ip2_ViscElMat_ViscElMat_ViscElPhys(), Law2_ScGeom_ViscElPhys_Basic(), step, DT)
    nsteps = int(math.ceil((1.2 * d_rupt - GAP0) / (V * DT))) + 2
    O.run(nsteps, True)
    rows = st['rows']
    assert rows[-1][1] > 1.2 * d_rupt
    assert abs(st['kn'] - KN_PAIR) < 1e-9 * KN_PAIR, st['kn']   # series combination check
    params = [('R1', R1), ('R2', R2), ('rho', RHO), ('gamma_s', GAMMA), ('theta_rad', THETA),
              ('V_b', VB), ('kappa', kappa), ('R_geo', Rg), ('R_prime', Rp), ('r', r),
              ('d_rupt', d_rupt), ('lambda', lam), ('k_n', KN_PAIR), ('c_n', 0), ('mu', 0),
              ('v', V), ('gap0', GAP0), ('dt', DT), ('gravity', 0)]
    write_series(SCRIPT, name, 'Richefeu (Vo et al. 2019) capillary bridge applied by PyRunner + YADE ViscElMat '
                 'linear contact; driven pull-off of R1=%g m, R2=%g m at %g m/s' % (R1, R2, V), params, rows)
    rupt = max(r_[1] for r_ in rows if r_[6] == 1)
    write_csv(SCRIPT, name + '_scalars', 'scalars of %s.csv: largest recorded gap with bridge, kappa*R' % name,
              params, 'quantity,value',
              [('rupture_gap_m', rupt), ('contact_force_N', f0), ('d_rupt_m', d_rupt), ('lambda_m', lam)])
    print('%s: d_rupt=%.6e rupture_gap=%.6e lambda=%.6e kappa*R=%.6e steps=%d' %
          (name, d_rupt, rupt, lam, f0, len(rows)))


run('richefeu_equal', 5e-6, 5e-6)
run('richefeu_ratio3', 5e-6, 15e-6)
sys.exit(0)
