#!/usr/bin/env bash
# make deps: installs what is missing, says nothing when nothing is.
#   Debian packages with apt-get; the browser test driver with npm.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)

# Build: compilers and libraries.  Tests: curl, nginx, wrk, chromium, redis-server.
# Benchmarks: draco (the baseline codec).  Fuzzing: clang's runtime.
# The WebAssembly decoders: wasm-ld, wasi-libc and clang's wasm32 runtime.
# The viewer page's script: esbuild.
packages="build-essential pkg-config clang libclang-rt-14-dev esbuild
  libuv1-dev libmicrohttpd-dev libcjson-dev libstb-dev libosmesa6-dev
  libassimp-dev zlib1g-dev libhiredis-dev
  curl nginx wrk chromium python3 nodejs npm redis-server
  libdraco-dev draco
  lld wasi-libc libclang-rt-14-dev-wasm32"

missing=""
for p in $packages; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing="$missing $p"
done
# node and npm may come from outside Debian (nodesource, nvm): take them as they are.
if command -v node >/dev/null && command -v npm >/dev/null; then
    missing=$(echo "$missing" | tr ' ' '\n' | grep -vx -e nodejs -e npm | tr '\n' ' ')
fi
missing=$(echo $missing)
if [ -n "$missing" ]; then
    echo "make deps: installing $missing"
    sudo=""; [ "$(id -u)" -eq 0 ] || sudo=sudo
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq $missing >/dev/null
fi

# playwright-core drives Debian's chromium; it never downloads a browser.
# three (r170) is the peer of www/js/three/W3DCLoader.js in its test page.
if [ ! -d "$root/tests/browser/node_modules/playwright-core" ] || [ ! -d "$root/tests/browser/node_modules/three" ]; then
    echo "make deps: installing the browser test driver and three.js (npm ci in tests/browser)"
    (cd "$root/tests/browser" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
fi
