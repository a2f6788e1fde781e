#!/usr/bin/env bash
# The GPU benchmark, ready for a machine with a GPU: builds in release, then prints the table of
# dense frictional beds of 2600, 20k, 100k and 1M grains and of the paper bed with lid batched at
# R = 1, 16, 64 (prepared once into out/bench), the large beds again with their grains left in
# input order (what laying them out in cell order gains), the 5M-grain size test, and the per-pass profile
# of the paper bed. Everything also goes to ${OUT:-out/gpu}/table.txt. Meant to finish in under 8
# minutes on an H100 (about 2 of them building).
#
# Usage: benches/gpu.sh            (from the repository root)
set -euo pipefail
out="${OUT:-out/gpu}"
mkdir -p "$out"
cargo build --release 2>&1 | tail -1
bin=target/release/vibrodem
{
  "$bin" adapters
  "$bin" bench --sizes 2600,20000,100000,1000000 --replicas 1,16,64 --steps 2000 --work out/bench
  echo "the same dense beds with their grains left in (random) input order, not cell order:"
  "$bin" bench --sizes 100000,1000000 --replicas 1 --steps 2000 --work out/bench --set run.grain_order=input
  "$bin" bench --large 5000000 --steps 20
  "$bin" bench --steps 2000 --profile scenarios/paper/lid.toml --state out/bench/lid.state
} 2>&1 | tee "$out/table.txt"
