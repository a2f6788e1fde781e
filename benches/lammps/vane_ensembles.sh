#!/usr/bin/env bash
# The vane against LAMMPS `fix rigid`: <Omega> of the torque-driven vane in the vibrated flat bed
# (scenarios/bench/vane2600.toml, twin benches/lammps/vane2600.in), over an ensemble of runs per
# code from the same prepared packing, each run's torque changed by a tiny amount
# (T (1 + k PERTURB), k = 0..N-1) so that the runs' chaotic trajectories part: a vane-stirred bed has
# long-lived states, and single runs of the two codes need not agree. Prints each run's <Omega>
# over the window, and per code the ensemble mean with its standard error (spread / sqrt(N)), and
# their difference in units of the combined error.
#
# Usage: benches/lammps/vane_ensembles.sh        (from the repository root, after cargo build --release)
# Environment: N=4 (runs per code), F=200 (Hz), TRANSIENT_S=0.05, WINDOW_S=0.15, PERTURB=1e-4,
#              WORK=out/vane, LMP=lmp
set -euo pipefail
n="${N:-4}"; f="${F:-200}"; tr_s="${TRANSIENT_S:-0.05}"; win_s="${WINDOW_S:-0.15}"
work="${WORK:-out/vane}"; lmp="${LMP:-lmp}"; eps="${PERTURB:-1e-4}"
bin="target/release/vibrodem"; scen="scenarios/bench/vane2600.toml"
[ -x "$bin" ] || { echo "vane_ensembles.sh: build first: cargo build --release" >&2; exit 1; }
command -v "$lmp" >/dev/null 2>&1 || { echo "vane_ensembles.sh: LAMMPS '$lmp' not found (apt-get install -y lammps)" >&2; exit 1; }
mkdir -p "$work"
[ -f "$work/bed.state" ] || "$bin" prepare "$scen" --out "$work/bed.state" >&2
"$bin" export "$work/bed.state" --format lammps-data --scenario "$scen" --out "$work/vane.data" >&2

# steps as the sweep counts them: transient rounded, window rounded up to whole samples of 370
read -r steps transient torques < <(python3 - "$tr_s" "$win_s" "$n" "$eps" <<'PY'
import math, sys
tr, win, n, eps = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
dt, every = 2.7e-6, 370
t = round(tr / dt); w = math.ceil(round(win / dt) / every) * every
print(t + w, t, ",".join(repr(6e-3 * (1 + k * eps)) for k in range(n)))
PY
)

# the fix rigid infile (the scenario's mass and I_zz, the inertia tensor's shape from the members)
# and sum(x^2 + y^2) of the members for the torque's forces
read -r sr2 < <(python3 - "$work/vane.data" "$work/vane.body" <<'PY'
import sys
data, body = sys.argv[1:]
lines = open(data).read().split("\n")
i = lines.index("Atoms # sphere") + 2
mem = []
while lines[i].strip():
    w = lines[i].split()
    if w[1] == "2":
        mem.append(tuple(map(float, w[4:7])))
    i += 1
m, izz = 3.36e-3, 3.53e-7          # scenarios/bench/vane2600.toml
c = [sum(p[a] for p in mem) / len(mem) for a in range(3)]
d = [[p[a] - c[a] for a in range(3)] for p in mem]
mi = m / len(mem)
t = [[sum(mi * ((sum(x * x for x in r) if a == b else 0.0) - r[a] * r[b]) for r in d) for b in range(3)] for a in range(3)]
s = izz / t[2][2]
t = [[v * s for v in row] for row in t]
open(body, "w").write("1\n1 %r %r %r %r %r %r %r %r %r %r 0 0 0 0 0 0 0 0 0\n"
                      % (m, c[0], c[1], c[2], t[0][0], t[1][1], t[2][2], t[0][1], t[0][2], t[1][2]))
print(repr(sum(p[0] ** 2 + p[1] ** 2 for p in mem)))
PY
)

rows=()
# vibrodem: the ensemble as one batched sweep over the torque
"$bin" sweep "$scen" --state "$work/bed.state" --over "f=$f" \
  --over "bodies.0.torque_n_m=$torques" --set "sweep.transient_s=$tr_s" --set "sweep.window_s=$win_s" \
  --out "$work/vibrodem" >&2
while read -r t om; do rows+=("vibrodem $t $om"); done < <(python3 - "$work/vibrodem/points.json" <<'PY'
import json, sys
for p in json.load(open(sys.argv[1])):
    print(p["params"]["bodies.0.torque_n_m"], p["vane_omega_rad_s"]["mean"])
PY
)
# LAMMPS: one run per torque
k=0
for t in ${torques//,/ }; do
  log="$work/lammps_$k.log"
  OMP_NUM_THREADS=1 "$lmp" -in benches/lammps/vane2600.in -var data "$work/vane.data" -var body "$work/vane.body" \
    -var sr2 "$sr2" -var T "$t" -var freq "$f" -var steps "$steps" -log "$log" -screen none >/dev/null
  om=$(python3 - "$log" "$transient" <<'PY'
import sys
log, tr = sys.argv[1], int(sys.argv[2])
cols, rows = None, []
for line in open(log):
    w = line.split()
    if w[:2] == ["Step", "Time"]:
        cols = w
    elif line.startswith("Loop time"):
        cols = None
    elif cols and len(w) == len(cols):
        r = dict(zip(cols, map(float, w)))
        if r["Step"] > tr:
            rows.append(r["v_omega"])
print(sum(rows) / len(rows))
PY
)
  rows+=("lammps $t $om"); k=$((k + 1))
done

printf '%s\n' "${rows[@]}" | python3 -c "
import math, sys
rows = [l.split() for l in sys.stdin if l.strip()]
print(f'{\"code\":<9} {\"torque (N m)\":>16} {\"<Omega> (rad/s)\":>16}')
for c, t, o in rows:
    print(f'{c:<9} {float(t):>16.10e} {float(o):>16.5f}')
stat = {}
for code in ('vibrodem', 'lammps'):
    v = [float(r[2]) for r in rows if r[0] == code]
    m = sum(v) / len(v)
    se = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1) / len(v)) if len(v) > 1 else float('nan')
    stat[code] = (m, se)
    print(f'{code}: ensemble of {len(v)}: <Omega> = {m:.4f} +- {se:.4f} rad/s')
(a, ea), (b, eb) = stat['vibrodem'], stat['lammps']
print(f'difference {a - b:+.4f} rad/s = {(a - b) / math.hypot(ea, eb):+.2f} combined standard errors')
"
echo "# f = $f Hz, $n runs per code, ${tr_s} s transient + ${win_s} s window ($steps steps); work in $work"
