#!/usr/bin/env bash
# make soak: the load suite at full size: 1000 keep-alive connections for
# 60 s per route, 500 slow-loris connections for 60 s, then a 5-minute soak
# whose RSS must stay flat.  About 9 minutes.
export LOAD_CONNS=${LOAD_CONNS:-1000} LOAD_SECONDS=${LOAD_SECONDS:-60}
export SLOW_N=${SLOW_N:-500} SLOW_SECONDS=${SLOW_SECONDS:-60} SLOW_TIMEOUT_S=${SLOW_TIMEOUT_S:-10}
export SOAK_SECONDS=${SOAK_SECONDS:-300}
exec "$(dirname "$0")/run.sh"
