#!/usr/bin/env bash
# After the four figure scripts: reads their finished sweeps back (nothing is rerun), fits, draws
# and writes docs/reproduction-full.md, the full profile's report.
set -euo pipefail
cargo build --release 2>&1 | tail -1
exec target/release/vibrodem report --work "${WORK:-out/report}"
