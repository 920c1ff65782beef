"""Turn a wetted drum checkpoint (the `paper` preset's wet flow, d_min = 10 um) into the inputs of
liggghts_wet_time.in, so that LIGGGHTS times the same particles in the same state as `drum bench
--from CKPT`:

    python3 checkpoint2wet.py CKPT OUTDIR [DRUM]

writes into OUTDIR (which must not hold these files yet):
  wet_state.data  positions, velocities and spins of every particle (LIGGGHTS data file; atom type
                  = size class + 1, type 4 is the wall; no contact history, as dump2data.py);
  drum.stl        the checkpoint's drum (48-sided prism, 192 triangles as make_drum_stl.py), turned
                  to the checkpoint's drum angle;
  wet_params.in   LIGGGHTS variables with the resolved values of the checkpoint's configuration
                  (from `DRUM config`, DRUM default `drum` on PATH);
  wet_group.in    the group `wet`: the checkpoint's wet particles (read after the atoms).

The wet law is LIGGGHTS' own `cohesion easo/capillary/viscous` (Soulie's capillary force, a
viscous normal and tangential force, a bridge made at contact and broken at Lian's rupture
distance), not the Richefeu law of the paper, which LIGGGHTS does not have. Its inputs (see
benches/peers/README.md, "The wet comparison", also for the pairs on which the two laws act
differently): the wet particles of the checkpoint carry liquid, the others none; the liquid
content and the contact angle make a d_min-d_min bridge hold drum's volume and break at drum's
distance; the viscous force is cut off at drum's asperity height. Every check comes before the
first file is written, and wet_state.data is written last, as the mark of a whole conversion.
Needs h5py (the repository's .venv has it) and numpy.
"""
import math
import os
import subprocess
import sys
import tomllib

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from make_drum_stl import facet_cylinder  # noqa: E402


def resolved_config(config_toml, drum):
    """The `[derived]` tables drum resolves from a configuration (TOML text)."""
    out = subprocess.run([drum, "config", "/dev/stdin"], input=config_toml.encode(),
                         capture_output=True, check=True)
    return tomllib.loads(out.stdout.decode())


def write_stl(path, radius, length, sides, angle):
    """drum.stl of make_drum_stl.py, every vertex turned by `angle` [rad] about +z."""
    c, s = math.cos(angle), math.sin(angle)
    with open(path, "x") as f:
        f.write("solid drum\n")
        for tri in facet_cylinder(radius, length, sides):
            a, b, d = (np.array([c * x - s * y, s * x + c * y, z]) for x, y, z in tri)
            nrm = np.cross(b - a, d - a)
            nrm /= np.linalg.norm(nrm)
            f.write(" facet normal %.9e %.9e %.9e\n  outer loop\n" % tuple(nrm))
            for v in (a, b, d):
                f.write("   vertex %.9e %.9e %.9e\n" % tuple(v))
            f.write("  endloop\n endfacet\n")
        f.write("endsolid drum\n")


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit("usage: checkpoint2wet.py CKPT OUTDIR [DRUM]")
    ckpt, out = sys.argv[1], sys.argv[2]
    drum = sys.argv[3] if len(sys.argv) == 4 else "drum"
    f = h5py.File(ckpt, "r")
    if f.attrs["kind"] != "drum-checkpoint":
        sys.exit(f"{ckpt}: not a drum checkpoint")
    if not f["scenario"].attrs["wetted"]:
        sys.exit(f"{ckpt}: the drum is not wetted yet (time from a checkpoint after the wetting)")
    cfg = f.attrs["config_toml"]
    cfg = cfg.decode() if isinstance(cfg, bytes) else cfg
    res = resolved_config(cfg, drum)
    user, der = tomllib.loads(cfg), res["derived"]
    dr = der["drum"]
    p = f["particles"]
    x, v, w = (np.asarray(p[k]) for k in ("position", "velocity", "angular_velocity"))
    radius, cls, wet = np.asarray(p["radius"]), np.asarray(p["class"]), np.asarray(p["wet"])
    rho = user["particles"]["density"]
    rotation = float(f.attrs["rotation"])
    law = der["pairs"][0]["law"]
    if law["model"] != "linear":
        sys.exit(f"{ckpt}: contact model {law['model']}; this deck has the linear law only")
    # The deck puts one law on every type pair and the walls: refuse a configuration
    # whose class pairs or walls differ (e.g. class_series damping).
    keys = ("k_n", "k_t", "gamma_n", "gamma_t")
    laws = [(tuple(pr["law"].get(k) for k in keys), pr["friction"]) for pr in der["pairs"]]
    laws += [(tuple(wl["law"].get(k) for k in keys), wl["friction"]) for wl in der.get("walls", [])]
    if len(set(laws)) != 1:
        sys.exit(f"{ckpt}: the class pairs and walls have different laws; this deck has one law for all")
    if "liquid" not in user:
        sys.exit(f"{ckpt}: no [liquid] table: not a wet configuration")
    liq = user["liquid"]
    theta = math.radians(liq["contact_angle_deg"])
    # LIGGGHTS reads contactAngle in degrees and combines two as
    # contactAngleEff = 0.5 theta_i theta_j [rad] (a product, in easo/capillary/viscous), which
    # then enters the rupture distance (1 + contactAngleEff / 2) V^(1/3): theta_L = sqrt(2 theta)
    # gives contactAngleEff = drum's theta.
    theta_liggghts_deg = math.degrees(math.sqrt(2 * theta))
    d_min = der["d_min"]
    # drum's bridge of two d_min particles holds V_b = w V(d_min) (bridge_volume "smaller";
    # "mean" gives the same for equal particles). LIGGGHTS' holds 0.5 c V_p (1 - sqrt(1 - 1/4))
    # from each (c its surfaceLiquidContent, a volume fraction in the code), and both break at
    # (1 + theta/2) V_b^(1/3) (Lian): the same V_b gives the same rupture distance. (Unequal
    # pairs get more than drum's w V(smaller): 4.5 times for d_min with 3 d_min, 8.2 with 5.)
    share = 1 - math.sqrt(1 - 0.25)
    content = liq["liquid_content"] / share
    rupture = (1 + 0.5 * theta) * (liq["liquid_content"] * math.pi / 6 * d_min ** 3) ** (1 / 3)
    # LIGGGHTS breaks a bridge beyond (ratio - 1)(r_i + r_j) and lists pairs to 1.1 x ratio x
    # (r_i + r_j): the ratio must hold the d_min pair's rupture distance.
    max_ratio = (d_min + rupture) / d_min * 1.001
    # The viscous force's gap is cut off at s_min / r_eff (drum: the asperity height).
    asperity = liq["asperity_per_d_min"] * d_min
    min_ratio = asperity / (0.25 * d_min)
    ids = [str(k + 1) for k in np.flatnonzero(wet)]
    state_hash = f.attrs["state_blake3"]
    state_hash = state_hash.decode() if isinstance(state_hash, bytes) else state_hash
    os.makedirs(out, exist_ok=True)

    write_stl(os.path.join(out, "drum.stl"), dr["radius"], dr["length"], dr["sides"],
              2 * math.pi * rotation)
    with open(os.path.join(out, "wet_params.in"), "x") as g:
        g.write(f"# from {ckpt}: resolved by `{drum} config`; see checkpoint2wet.py\n")
        g.write(f"# state_blake3 {state_hash}\n")
        for name, value in [
            ("dt", der["dt"]), ("g", dr["gravity"]), ("period", dr["period"]),
            ("kn", law["k_n"]), ("kt", law["k_t"]), ("gn", law["gamma_n"]),
            ("gt", law["gamma_t"]), ("mu", der["pairs"][0]["friction"]),
            ("skin", der["skin"]), ("sigma", liq["surface_tension"]),
            ("eta", liq["viscosity"]), ("theta", theta_liggghts_deg), ("content", content),
            ("maxratio", max_ratio), ("minratio", min_ratio),
        ]:
            g.write(f"variable {name} equal {value!r}\n")
    with open(os.path.join(out, "wet_group.in"), "x") as g:
        g.write(f"# the {len(ids)} wet particles of {len(x)} in {ckpt}\n")
        for i in range(0, len(ids), 40):
            g.write(f"group wet id {' '.join(ids[i:i + 40])}\n")

    # Last, as the mark of a complete conversion (wet_sitting.sh).
    half = 0.5 * dr["length"]
    box = dr["radius"] * 1.05
    with open(os.path.join(out, "wet_state.data"), "x") as g:
        g.write(f"LIGGGHTS data file: drum checkpoint {os.path.basename(ckpt)} "
                f"(step {int(f.attrs['step'])}, rotation {rotation:.6f})\n\n")
        g.write(f"{len(x)} atoms\n4 atom types\n\n")
        g.write(f"{-box:.9e} {box:.9e} xlo xhi\n{-box:.9e} {box:.9e} ylo yhi\n")
        g.write(f"{-half * 1.05:.9e} {half * 1.05:.9e} zlo zhi\n\nAtoms\n\n")
        for k in range(len(x)):
            g.write("%d %d %.17e %.17e %.17e %.17e %.17e\n"
                    % (k + 1, cls[k] + 1, 2 * radius[k], rho, *x[k]))
        g.write("\nVelocities\n\n")
        for k in range(len(x)):
            g.write("%d %.17e %.17e %.17e %.17e %.17e %.17e\n" % (k + 1, *v[k], *w[k]))
    print(f"wrote {out}/wet_state.data ({len(x)} particles, {len(ids)} wet), drum.stl "
          f"(d_c {dr['diameter']:.4e} m, L {dr['length']:.4e} m, turned {rotation:.4f} rotations), "
          f"wet_params.in (dt {der['dt']:.3e} s, liquid content {content:.4f}, "
          f"maxSeparationDistanceRatio {max_ratio:.4f})")


if __name__ == "__main__":
    main()
