#!/usr/bin/env bash
# Fig. 2 of the paper: K(f) for gamma_n = 2.9e5 .. 2.9e8 (64 points), in 8-minute chunks.
exec "$(dirname "$0")/run_part.sh" gamma_n
