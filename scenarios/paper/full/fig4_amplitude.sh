#!/usr/bin/env bash
# Fig. 4 of the paper: K against A (and S) at 200, 400, 800 Hz (12 points), in 8-minute chunks.
exec "$(dirname "$0")/run_part.sh" A
