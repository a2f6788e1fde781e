#!/usr/bin/env bash
# Packs into .gpu/ (git-ignored) what benches/gpu.sh needs on an x86-64 Linux machine with a GPU
# but no compiler and no network, such as this workplace's device machine: the release binary
# (stripped: 12 MB), Debian's Vulkan loader as a .deb (unpacked there only where the machine has
# none) and the paper bed with lid, prepared (minutes on lavapipe; taken from
# out/bench/lid.state or out/report/standard/bed.state where one exists). Then carry .gpu and run
# `VIBRODEM_BIN=.gpu/vibrodem benches/gpu.sh` there.
set -euo pipefail
cd "$(dirname "$0")/.."
pack=.gpu
mkdir -p "$pack" out/bench
cargo build --release 2>&1 | tail -1
strip -o "$pack/vibrodem" target/release/vibrodem
rm -f "$pack"/libvulkan1_*.deb
(cd "$pack" && apt-get download libvulkan1 >/dev/null)
state=out/bench/lid.state
if [ ! -f "$state" ]; then
  if [ -f out/report/standard/bed.state ]; then
    cp out/report/standard/bed.state "$state"
  else
    target/release/vibrodem prepare scenarios/paper/lid.toml --out "$state"
  fi
fi
cp "$state" "$pack/lid.state"
ls -l "$pack"
du -sh "$pack"
