#!/usr/bin/env bash
# Fig. 3 of the paper: K(f) for k_n = 3e7, 6.1e7, 1.2e8 (48 points), in 8-minute chunks.
exec "$(dirname "$0")/run_part.sh" k_n
