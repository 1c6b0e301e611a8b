#!/usr/bin/env bash
# The steps of the Dockerfile, as one script that the image build RUNs and
# tests/docker/run.sh runs here (no container engine needed to check them).
#
#   tools/docker-steps.sh packages build|runtime   the Debian packages a stage installs
#   tools/docker-steps.sh deps build|runtime       apt-get installs them (as root)
#   tools/docker-steps.sh build                    the two programs, the viewer page's script
#                                                  and the demo content
#   tools/docker-steps.sh install DESTDIR          the runtime files under DESTDIR:
#                                                  usr/local/bin/{w3dc,w3dc-server},
#                                                  srv/w3dc/{www,config,content}
#
# The build stage has only what building needs: compilers and -dev
# libraries, and what tools/content.sh fetches the demo models with (npm,
# node, apt-get download); no chromium, nginx, wrk or draco (tests and
# benchmarks, tools/deps.sh).  The runtime stage has the shared libraries the
# programs link, nothing else.
#   BUILD (build/release): the build folder; CONTENT (content): the packages.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
: "${BUILD:=build/release}"
: "${CONTENT:=content}"

build_packages="make build-essential pkg-config ca-certificates
  libuv1-dev libmicrohttpd-dev libcjson-dev libstb-dev libosmesa6-dev libassimp-dev zlib1g-dev
  libhiredis-dev esbuild
  nodejs npm"
# The shared libraries of the -dev packages above that the programs link
# (tests/docker/run.sh checks the list against ldd).
runtime_packages="libuv1 libmicrohttpd12 libcjson1 libosmesa6 libassimp5 zlib1g libhiredis0.14"

packages() {
    case ${1:-} in
    build) echo $build_packages ;;
    runtime) echo $runtime_packages ;;
    *) echo "usage: $0 packages build|runtime" >&2; exit 2 ;;
    esac
}

case ${1:-} in
packages)
    packages "${2:-}" ;;
deps)
    list=$(packages "${2:-}")
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends $list >/dev/null
    # The build stage keeps the lists for tools/content.sh's apt-get download.
    [ "$2" = build ] || rm -rf /var/lib/apt/lists/* ;;
build)
    cd "$root"
    make -j"$(nproc)" BUILD="$BUILD" "$BUILD/bin/w3dc" "$BUILD/bin/w3dc-server" www/js/main.bundle.js
    W3DC_BIN="$root/$BUILD/bin" tools/content.sh "$CONTENT" ;;
install)
    dest=${2:?usage: $0 install DESTDIR}
    cd "$root"
    mkdir -p "$dest/usr/local/bin" "$dest/srv/w3dc"
    install -m 755 "$BUILD/bin/w3dc" "$BUILD/bin/w3dc-server" "$dest/usr/local/bin/"
    mkdir -p "$CONTENT" "$dest/srv/w3dc/content"
    cp -R www config "$dest/srv/w3dc/"
    cp -R "$CONTENT/." "$dest/srv/w3dc/content/" ;;
*)
    sed -n '2,/^set -eu/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2
    exit 2 ;;
esac
