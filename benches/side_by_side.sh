#!/usr/bin/env bash
# vibrodem and LAMMPS side by side on this machine, in one go: the speed benchmark's two scenes
# (scenarios/bench/flat2600.toml: a settled 2600-grain flat bed in the 90 mm cylinder;
# scenarios/paper/no_lid.toml: the same on the paper's conical floor), vibrated at 200 Hz,
# from the same packing, for the same steps. Prints particle-steps/s, the ratios, and the mean
# kinetic energy each code measures (with the standard error of its samples).
#
# Usage: benches/side_by_side.sh [STEPS]    (default 3700; run from the repository root)
# Environment: BASE=path/to/older/vibrodem   also time an older binary on the same scenes
#              WORK=DIR                       prepared states and dumps (default out/bench)
# Needs: a release build (cargo build --release), and LAMMPS (apt-get install -y lammps) for
# its rows; without lmp they are skipped, with a message.
set -euo pipefail
steps="${1:-3700}"
work="${WORK:-out/bench}"
bin="target/release/vibrodem"
[ -x "$bin" ] || { echo "side_by_side.sh: build first: cargo build --release" >&2; exit 1; }
mkdir -p "$work"
declare -A scen=([flat2600]=scenarios/bench/flat2600.toml [cone2600]=scenarios/paper/no_lid.toml)

mean_k() { # series.csv -> mean and standard error of K_J over the samples after step 0
  python3 - "$1" <<'PY'
import csv, math, sys
k = [float(r["K_J"]) for r in csv.DictReader(open(sys.argv[1])) if int(r["step"]) > 0]
m = sum(k) / len(k)
se = math.sqrt(sum((x - m) ** 2 for x in k) / (len(k) - 1) / len(k)) if len(k) > 1 else float("nan")
print(f"{m:.4e} {se:.1e}")
PY
}

rows=()
for s in flat2600 cone2600; do
  st="$work/$s.state"
  if [ ! -f "$st" ]; then
    echo "preparing $s into $st ..." >&2
    "$bin" prepare "${scen[$s]}" --out "$st" >&2
  fi
  for b in "$bin" ${BASE:-}; do
    out="$work/$s.$(basename "$b")"
    "$b" run "${scen[$s]}" --state "$st" --steps "$steps" --dump-every "$steps" --out "$out" >/dev/null 2>"$out.log" \
      || { echo "$b failed on $s: $(tail -1 "$out.log")" >&2; exit 1; }
    ps=$(python3 -c "import json,sys; print('%.4g' % json.load(open('$out/summary.json'))['particle_steps_per_s'])")
    rows+=("$s vibrodem($(basename "$b")) 1 $ps $(mean_k "$out/series.csv")")
  done
  mkdir -p "$work/dumps/$s"
  cp "$work/$s.$(basename "$bin")/dump.lammpstrj" "$work/dumps/$s/dump.lammpstrj"
done

if command -v lmp >/dev/null 2>&1; then
  while read -r scene drive ranks nsteps secs ps k krot; do
    [ "$scene" = scene ] && continue
    case "$scene" in \#*) continue ;; esac
    rows+=("$scene lammps $ranks $ps $k -")
  done < <(DUMPS="$work/dumps" DRIVE=sine benches/lammps/run.sh "$steps")
else
  echo "lmp not found: LAMMPS rows skipped (apt-get install -y lammps)" >&2
fi

printf '%s\n' "${rows[@]}" | python3 -c "
import sys
rows = [l.split() for l in sys.stdin if l.strip()]
print(f'{\"scene\":<9} {\"code\":<22} {\"ranks\":>5} {\"particle-steps/s\":>17} {\"vs vibrodem\":>11} {\"mean K (J)\":>11} {\"s.e.\":>8}')
for scene in dict.fromkeys(r[0] for r in rows):
    mine = [r for r in rows if r[0] == scene]
    base = float(mine[0][3])
    for r in mine:
        print(f'{r[0]:<9} {r[1]:<22} {r[2]:>5} {float(r[3]):>17.3e} {float(r[3]) / base:>11.2f} {float(r[4]):>11.4e} {r[5]:>8}')
"
echo "$steps steps of 2.7e-6 s from the prepared packings in $work; LAMMPS drives the walls as A sin(2 pi f t) (DRIVE=sine)"
