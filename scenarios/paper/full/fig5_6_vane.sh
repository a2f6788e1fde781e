#!/usr/bin/env bash
# Figs. 5 and 6 of the paper: the vane's <Omega> and K_v against f at gamma_n = 2.9e6 and 2.9e7
# (32 points, bed with lid and vane), in 8-minute chunks.
exec "$(dirname "$0")/run_part.sh" vane
