#!/usr/bin/env bash
# LAMMPS twins of the speed benchmark's scenes, from the engine's prepared packings.
#
# Usage: benches/lammps/run.sh [STEPS]          (default 3700 steps = 10 ms; run from anywhere)
# Environment:
#   DUMPS=DIR     where the packings are: DIR/<scene>/dump.lammpstrj, first frame (TIMESTEP 0)
#                 used (default /work/lammps_work)
#   SCENES="..."  scenes to run (default "flat2600 cone2600"; inputs benches/lammps/<scene>.in)
#   DRIVE=wiggle|sine  wall motion (default wiggle: LAMMPS's A - A cos(w t); sine: our engine's
#                 A sin(w t) with the walls as moving regions; see the .in files)
#   RANKS="1 2"   MPI rank counts (default "1 2"; ranks > 1 only if mpirun works here)
#   LMP=lmp       the LAMMPS binary
#
# For each scene it converts the dump (dump2data.py), runs LAMMPS with 1 rank and, if mpirun
# works, with 2, and prints one line per run: scene, drive, ranks, steps, loop seconds
# (LAMMPS's "Loop time"), particle-steps/s (= atoms * steps / seconds), and the mean
# translational K and rotational K_rot (J) over the thermo outputs (every 370 steps) excluding
# step 0. Logs go to a temporary directory, named on the last line.
set -u

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
steps="${1:-3700}"
case "$steps" in ''|*[!0-9]*) echo "usage: $0 [STEPS]" >&2; exit 2 ;; esac
dumps="${DUMPS:-/work/lammps_work}"
scenes="${SCENES:-flat2600 cone2600}"
drive="${DRIVE:-wiggle}"
ranks_list="${RANKS:-1 2}"
lmp="${LMP:-lmp}"
export OMP_NUM_THREADS=1

command -v "$lmp" >/dev/null 2>&1 || { echo "run.sh: LAMMPS binary '$lmp' not found" >&2; exit 1; }
tmp="$(mktemp -d "${TMPDIR:-/tmp}/lammps-bench.XXXXXX")"

mpi=(mpirun --allow-run-as-root --oversubscribe)
mpi_ok=0
if command -v mpirun >/dev/null 2>&1 && "${mpi[@]}" -np 2 true >"$tmp/mpirun-check.txt" 2>&1; then
  mpi_ok=1
fi

status=0
printf '%-9s %-6s %5s %7s %9s %13s %12s %12s\n' scene drive ranks steps seconds 'particle-st/s' 'mean_K_J' 'mean_Krot_J'
for scene in $scenes; do
  input="$here/$scene.in"
  dump="$dumps/$scene/dump.lammpstrj"
  data="$tmp/$scene.data"
  if [ ! -f "$input" ] || [ ! -f "$dump" ]; then
    echo "$scene: missing $input or $dump" >&2; status=1; continue
  fi
  if ! python3 "$here/dump2data.py" "$dump" "$data" >"$tmp/$scene.convert.txt" 2>&1; then
    echo "$scene: dump2data.py failed (see $tmp/$scene.convert.txt)" >&2; status=1; continue
  fi
  for np in $ranks_list; do
    log="$tmp/$scene.np$np.log"
    out="$tmp/$scene.np$np.out"
    args=(-in "$input" -var data "$data" -var steps "$steps" -var drive "$drive" -log "$log" -screen none)
    if [ "$np" = 1 ]; then
      "$lmp" "${args[@]}" >"$out" 2>&1
    elif [ "$mpi_ok" = 1 ]; then
      "${mpi[@]}" -np "$np" "$lmp" "${args[@]}" >"$out" 2>&1
    else
      printf '%-9s %-6s %5s %7s  skipped: mpirun does not work here (%s)\n' "$scene" "$drive" "$np" "$steps" "$tmp/mpirun-check.txt"
      continue
    fi
    rc=$?
    # Thermo block: "Step Time c_K c_Krot Atoms" header, rows until "Loop time of T on P procs
    # for N steps with A atoms".
    python3 - "$log" "$scene" "$drive" "$np" "$rc" <<'EOF' || status=1
import math, sys
log, scene, drive, np_, rc = sys.argv[1:]
rows, loop, cols = [], None, None
try:
    lines = open(log).read().splitlines()
except OSError:
    lines = []
for line in lines:
    w = line.split()
    if w[:2] == ["Step", "Time"]:
        cols, rows = w, []
    elif line.startswith("Loop time of"):
        # Loop time of T on P procs for N steps with A atoms
        loop = (float(w[3]), int(w[8]), int(w[11]))
        cols = None
    elif cols and len(w) == len(cols):
        try:
            rows.append(dict(zip(cols, map(float, w))))
        except ValueError:
            pass
if rc != "0" or loop is None:
    print(f"{scene:<9} {drive:<6} {np_:>5}  FAILED (rc {rc}; see {log})")
    sys.exit(1)
secs, nsteps, natoms = loop
after = [r for r in rows if r["Step"] > 0]
mean = lambda k: sum(r[k] for r in after) / len(after) if after else float("nan")
K, Krot = mean("c_K"), mean("c_Krot")
print(f"{scene:<9} {drive:<6} {np_:>5} {nsteps:>7} {secs:>9.3f} {natoms * nsteps / secs:>13.4g} "
      f"{K:>12.4e} {Krot:>12.4e}")
if not (math.isfinite(K) and math.isfinite(Krot)):
    print(f"{scene}: non-finite K (see {log})", file=sys.stderr)
    sys.exit(1)
EOF
  done
done
echo "# logs: $tmp"
exit $status
