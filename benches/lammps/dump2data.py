#!/usr/bin/env python3
"""Convert the first frame of a LAMMPS text dump into a data file for `atom_style sphere`.

Usage: dump2data.py DUMP DATA [--mass KG] [--box XLO XHI YLO YHI ZLO ZHI]

The dump must have the columns `id type x y z vx vy vz` and `radius` (`wx wy wz` are used when
present, else the spins are zero); other columns (fx fy fz ...) are ignored. Everything in SI.
The data file has an Atoms section in the sphere layout (id type diameter density x y z) with
density = mass / (4/3 pi r^3), so that LAMMPS's per-atom mass comes out as MASS (default
2.7e-4 kg, the paper's 0.27 g grains), and a Velocities section (id vx vy vz wx wy wz).
Default box: x, y in [-0.047, 0.047], z in [-0.002, 0.15] (the scenarios' domain).
Standard library only.
"""

import math
import sys

DEFAULT_MASS = 2.7e-4
DEFAULT_BOX = (-0.047, 0.047, -0.047, 0.047, -0.002, 0.15)


def read_first_frame(path):
    """Returns (timestep, list of dicts column -> string) for the dump's first frame."""
    with open(path) as fh:
        timestep = None
        natoms = None
        cols = None
        atoms = []
        for line in fh:
            if line.startswith("ITEM: TIMESTEP"):
                if cols is not None:
                    break  # the second frame starts: stop
                timestep = int(fh.readline().split()[0])
            elif line.startswith("ITEM: NUMBER OF ATOMS"):
                natoms = int(fh.readline().split()[0])
            elif line.startswith("ITEM: BOX BOUNDS"):
                for _ in range(3):
                    fh.readline()
            elif line.startswith("ITEM: ATOMS"):
                cols = line.split()[2:]
                if natoms is None:
                    raise SystemExit(f"{path}: ATOMS before NUMBER OF ATOMS")
                for _ in range(natoms):
                    vals = fh.readline().split()
                    if len(vals) != len(cols):
                        raise SystemExit(f"{path}: short atom line in the first frame")
                    atoms.append(dict(zip(cols, vals)))
                break
    if cols is None:
        raise SystemExit(f"{path}: no ATOMS section found")
    for need in ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"):
        if need not in cols:
            raise SystemExit(f"{path}: dump lacks column '{need}' (has: {' '.join(cols)})")
    return timestep, atoms


def main(argv):
    args = list(argv[1:])
    mass = DEFAULT_MASS
    box = DEFAULT_BOX
    pos = []
    while args:
        a = args.pop(0)
        if a == "--mass":
            mass = float(args.pop(0))
        elif a == "--box":
            box = tuple(float(args.pop(0)) for _ in range(6))
        elif a in ("-h", "--help"):
            print(__doc__)
            return 0
        else:
            pos.append(a)
    if len(pos) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    dump, data = pos
    timestep, atoms = read_first_frame(dump)
    atoms.sort(key=lambda a: int(a["id"]))
    ntypes = max(int(a["type"]) for a in atoms)
    xlo, xhi, ylo, yhi, zlo, zhi = box

    out = []
    out.append(f"LAMMPS data file (atom_style sphere) from {dump}, TIMESTEP {timestep}, "
               f"mass {mass!r} kg per grain, SI units")
    out.append("")
    out.append(f"{len(atoms)} atoms")
    out.append(f"{ntypes} atom types")
    out.append("")
    out.append(f"{xlo!r} {xhi!r} xlo xhi")
    out.append(f"{ylo!r} {yhi!r} ylo yhi")
    out.append(f"{zlo!r} {zhi!r} zlo zhi")
    out.append("")
    out.append("Atoms # sphere")
    out.append("")
    outside = 0
    for a in atoms:
        r = float(a["radius"])
        if r <= 0.0:
            raise SystemExit(f"{dump}: atom {a['id']} has radius {r}")
        dens = mass / (4.0 / 3.0 * math.pi * r ** 3)
        x, y, z = float(a["x"]), float(a["y"]), float(a["z"])
        if not (xlo <= x < xhi and ylo <= y < yhi and zlo <= z < zhi):
            outside += 1
        out.append(f"{a['id']} {a['type']} {2.0 * r!r} {dens!r} {a['x']} {a['y']} {a['z']}")
    if outside:
        raise SystemExit(f"{dump}: {outside} atoms lie outside the box {box}")
    out.append("")
    out.append("Velocities")
    out.append("")
    for a in atoms:
        w = [a.get(k, "0") for k in ("wx", "wy", "wz")]
        out.append(f"{a['id']} {a['vx']} {a['vy']} {a['vz']} {w[0]} {w[1]} {w[2]}")
    out.append("")
    with open(data, "w") as fh:
        fh.write("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
