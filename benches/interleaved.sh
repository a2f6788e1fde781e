#!/usr/bin/env bash
# Interleaved timing of several vibrodem binaries on the speed scenes: each round runs every
# binary on every scene once (so a slow spell of the machine hits all of them alike), and the
# table gives each binary's fastest round, the ratios to the last binary, and whether every
# binary wrote the same series.csv (a speed change must not move a number).
#
# Usage: benches/interleaved.sh BIN [BIN ...]     (run from the repository root)
# Environment: ROUNDS (default 3), STEPS (default 2000), WORK (prepared packings, default
#              out/bench: benches/side_by_side.sh prepares flat2600 and cone2600 there;
#              LID_STATE: a prepared paper bed with lid, default out/report/standard/bed.state,
#              made by `vibrodem prepare scenarios/paper/lid.toml --out FILE`; skipped if absent)
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: benches/interleaved.sh BIN [BIN ...]" >&2; exit 2; }
rounds="${ROUNDS:-3}"; steps="${STEPS:-2000}"; work="${WORK:-out/bench}"
lid="${LID_STATE:-out/report/standard/bed.state}"
scenes=("flat:scenarios/bench/flat2600.toml:$work/flat2600.state" "cone:scenarios/paper/no_lid.toml:$work/cone2600.state")
[ -f "$lid" ] && scenes+=("lid:scenarios/paper/lid.toml:$lid")
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for r in $(seq "$rounds"); do
  for sc in "${scenes[@]}"; do
    IFS=: read -r name file state <<<"$sc"
    [ -f "$state" ] || { echo "no packing $state: run benches/side_by_side.sh first" >&2; exit 1; }
    for b in "$@"; do
      rm -rf "$tmp/out"
      "$b" run "$file" --state "$state" --steps "$steps" --out "$tmp/out" >"$tmp/log" 2>&1 || { tail -1 "$tmp/log" >&2; exit 1; }
      python3 -c "import json,sys; print(sys.argv[1], sys.argv[2], json.load(open(sys.argv[3]))['wall_time_s'])" \
        "$name" "$b" "$tmp/out/summary.json" | tr '\n' ' ' >>"$tmp/times"
      md5sum <"$tmp/out/series.csv" | cut -c1-32 >>"$tmp/times"
    done
  done
done
python3 - "$tmp/times" "$@" <<'PY'
import sys, collections
best = collections.defaultdict(lambda: float("inf")); sums = collections.defaultdict(set)
for line in open(sys.argv[1]):
    name, b, t, md5 = line.split()
    best[(name, b)] = min(best[(name, b)], float(t)); sums[name].add(md5)
bins = sys.argv[2:]
print("scene  " + "  ".join(f"{b.split('/')[-1]:>18}" for b in bins) + "   ratios to the last   same series.csv")
for name in dict.fromkeys(k[0] for k in best):
    ts = [best[(name, b)] for b in bins]
    print(f"{name:6} " + "  ".join(f"{t:17.2f}s" for t in ts) + "   "
          + " ".join(f"{t / ts[-1]:.2f}x" for t in ts) + f"   {'yes' if len(sums[name]) == 1 else 'NO'}")
PY
