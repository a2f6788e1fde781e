#!/usr/bin/env bash
# The GPU benchmark: the table of dense frictional beds of 2600, 20k, 100k and 1M grains and of the
# paper bed with lid batched at R = 1, 16, 64, the large beds again with their grains left in input
# order (what laying them out in cell order gains), the 5M-grain size test, and the per-pass
# profile of the paper bed. Each row is printed as it is measured, and everything goes to
# ${OUT:-out/gpu}/table.txt too. Each part runs under its own time limit, so the whole ends within
# 8 minutes however slow the device is (a part cut off keeps the rows it printed).
#
# Usage, from the repository root:
#   benches/gpu.sh                          a workstation with Rust: builds in release, then runs
#   benches/gpu_pack.sh  (here), then  VIBRODEM_BIN=.gpu/vibrodem benches/gpu.sh  (there)
#                                           a machine with a GPU but no compiler or network (the
#                                           device machine of this workplace: carry .gpu/); the
#                                           pack holds the binary, the Vulkan loader and the
#                                           paper bed's prepared state
# First it names the GPU and its driver and runs `vibrodem selftest` (full) on it, writing
# ${OUT}/selftest.json: a number from an engine that is wrong on this GPU means nothing. It stops
# if the adapter vibrodem picks is a CPU adapter (a container without the GPU's Vulkan driver
# offers only lavapipe), unless GPU_ALLOW_CPU=1 (to try the script itself on lavapipe).
# Environment (all optional): GPU_SIZES (2600,20000,100000,1000000), GPU_REPLICAS (1,16,64),
# GPU_STEPS (2000), GPU_ORDER_SIZES (100000,1000000), GPU_LARGE (5000000), GPU_LIMIT_S (the
# table's limit, 140; the five other parts get a third of it each), GPU_SELFTEST_S (75),
# GPU_SELFTEST (full, or quick). With the defaults every part together ends within 8 minutes
# (75 + 140 + 5 x 46 s = 7.4 min, plus the start).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-out/gpu}"
mkdir -p "$out" out/bench
pack=.gpu
sizes="${GPU_SIZES:-2600,20000,100000,1000000}"
replicas="${GPU_REPLICAS:-1,16,64}"
steps="${GPU_STEPS:-2000}"
order_sizes="${GPU_ORDER_SIZES:-100000,1000000}"
large="${GPU_LARGE:-5000000}"
limit="${GPU_LIMIT_S:-140}"
part=$((limit / 3))

export PATH="$PATH:/usr/sbin:/sbin"
# The Vulkan loader, where the machine has none (the pack's .deb, unpacked into / as root). (grep
# without -q: with pipefail, ldconfig cut off by a closed pipe would read as "none".)
if ! ldconfig -p | grep 'libvulkan\.so\.1' >/dev/null; then
  if [ "$(id -u)" = 0 ] && ls "$pack"/libvulkan1_*.deb >/dev/null 2>&1; then
    for f in "$pack"/libvulkan1_*.deb; do dpkg -x "$f" /; done
    ldconfig
  else
    echo "benches/gpu.sh: no Vulkan loader (libvulkan.so.1): install libvulkan1, or run benches/gpu_pack.sh and run this as root" >&2
    exit 1
  fi
fi
# NVIDIA's driver mounted into a container may leave its Vulkan manifest where the loader does not look.
nv=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -z "${VK_DRIVER_FILES:-}" ] && [ -f "$nv" ]; then export VK_DRIVER_FILES="$nv"; fi

bin="${VIBRODEM_BIN:-}"
if [ -z "$bin" ]; then
  cargo build --release 2>&1 | tail -1
  bin=target/release/vibrodem
fi
# the paper bed's packing: prepared here once (minutes on a CPU adapter) or taken from the pack
if [ ! -f out/bench/lid.state ] && [ -f "$pack/lid.state" ]; then cp "$pack/lid.state" out/bench/lid.state; fi

# one part under its limit; a part that fails or is cut off is reported and the rest goes on
runpart() {
  local secs=$1
  shift
  set +e
  timeout --signal=INT --kill-after=10 "$secs" "$@"
  local rc=$?
  set -e
  if [ $rc -ne 0 ]; then echo "(exit $rc: $([ $rc -eq 124 ] && echo "cut off after $secs s" || echo failed): $*)"; fi
}

chosen=$("$bin" adapters --chosen) || { echo "benches/gpu.sh: vibrodem finds no usable adapter" >&2; exit 1; }
case "$chosen" in
  *", Cpu, "*)
    if [ "${GPU_ALLOW_CPU:-0}" != 1 ]; then
      echo "benches/gpu.sh: vibrodem would run on a CPU adapter: $chosen" >&2
      "$bin" adapters >&2 || true
      echo "benches/gpu.sh: install the GPU's Vulkan driver (or set VK_DRIVER_FILES to its manifest); GPU_ALLOW_CPU=1 runs anyway" >&2
      exit 1
    fi ;;
esac
stlimit="${GPU_SELFTEST_S:-75}"
stmode=(); [ "${GPU_SELFTEST:-full}" = quick ] && stmode=(--quick)

{
  echo "$("$bin" --version) on $(hostname), $(date -u +%Y-%m-%dT%H:%MZ)"
  if command -v nvidia-smi >/dev/null; then
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader || nvidia-smi -L
  fi
  echo "adapter: $chosen"
  "$bin" adapters
  runpart "$stlimit" "$bin" selftest "${stmode[@]}" --out "$out"
  runpart "$limit" "$bin" bench --sizes "$sizes" --replicas "$replicas" --steps "$steps" --work out/bench
  echo "the same dense beds with their grains left in (random) input order, not cell order:"
  runpart "$part" "$bin" bench --sizes "$order_sizes" --replicas 1 --steps "$steps" --work out/bench --set run.grain_order=input
  runpart "$part" "$bin" bench --large "$large" --steps 20
  runpart "$part" "$bin" bench --steps "$steps" --profile scenarios/paper/lid.toml --state out/bench/lid.state
  # the list order (src/sim/neighbor.rs slot_major_for): slot-major on a GPU by default; the
  # sphere-major order a CPU adapter gets, timed on this GPU beside it
  echo "the dense beds and the paper bed again, lists sphere-major (VIBRODEM_LIST_ORDER=sphere):"
  runpart "$part" env VIBRODEM_LIST_ORDER=sphere "$bin" bench --sizes "$order_sizes" --replicas 1 --steps "$steps" --work out/bench
  runpart "$part" env VIBRODEM_LIST_ORDER=sphere "$bin" bench --steps "$steps" --profile scenarios/paper/lid.toml --state out/bench/lid.state
} 2>&1 | tee "$out/table.txt"
