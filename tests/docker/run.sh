#!/usr/bin/env bash
# Suite "docker": the Dockerfile's steps without a container engine.
# Debian 12's podman cannot run a container on this machine (crun:
# "setrlimit RLIMIT_NOFILE: Operation not permitted"), so the image's steps
# live in tools/docker-steps.sh, and this suite runs them here:
#
#  - the Dockerfile runs nothing but tools/docker-steps.sh;
#  - the build context (.dockerignore applied, as Docker matches it) has
#    what building needs: make resolves the two programs there, and it holds
#    no build output, no content, no test driver;
#  - the build stage's packages are Debian packages, and none of the test
#    or benchmark ones (chromium, nginx, wrk, draco);
#  - the runtime stage's packages, with what they depend on, provide every
#    shared library the built programs load (ldd, dpkg -S);
#  - `install DESTDIR` into a temporary root, a package packed into its
#    content, then the Dockerfile's CMD (its address made a free loopback
#    port) run from the installed WORKDIR: /healthz, the catalog, the
#    viewer and the three.js loader answer.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
. "$root/tests/lib.sh"
: "${W3DC_BIN:=$root/build/bin}"
steps=$root/tools/docker-steps.sh
tmp=$(mktemp -d "${TMPDIR:-/tmp}/w3dc-docker.XXXXXX")
server_pid=
trap '[ -z "$server_pid" ] || kill "$server_pid" 2>/dev/null; rm -rf "$tmp"' EXIT

# ---- the Dockerfile ----
others=$(grep -E '^RUN ' "$root/Dockerfile" | grep -v 'docker-steps.sh' || true)
t_check "Dockerfile: every RUN is tools/docker-steps.sh" test -z "$others"
cmd=$(python3 -c 'import json, re, sys; print(json.dumps(json.loads(re.search(r"^CMD (\[.*\])$", open(sys.argv[1]).read(), re.M).group(1))))' "$root/Dockerfile")
workdir=$(grep -E '^WORKDIR ' "$root/Dockerfile" | tail -n 1 | cut -d' ' -f2)
t_check "Dockerfile: a CMD ($cmd) and a runtime WORKDIR ($workdir)" test -n "$cmd" -a -n "$workdir"

# ---- the build context ----
# Docker's .dockerignore: patterns from the context's root, '**' any
# number of folders, '*' and '?' within one; a folder excluded excludes
# what is in it.
(cd "$root" && git ls-files --cached --others --exclude-standard) | python3 -c '
import re, sys, os, shutil
root, ctx = sys.argv[1], sys.argv[2]
pats = []
for line in open(os.path.join(root, ".dockerignore")):
    p = line.strip()
    if p and not p.startswith("#"):
        rx = re.escape(p).replace(r"\*\*/", "(.*/)?").replace(r"\*", "[^/]*").replace(r"\?", "[^/]")
        pats.append(re.compile(rx + "(/.*)?$"))
for f in sys.stdin.read().split("\n"):
    if f and not any(p.match(f) for p in pats) and os.path.isfile(os.path.join(root, f)):
        os.makedirs(os.path.join(ctx, os.path.dirname(f)), exist_ok=True)
        shutil.copy2(os.path.join(root, f), os.path.join(ctx, f))
' "$root" "$tmp/ctx"
t_check "context: make resolves w3dc, w3dc-server and the viewer page's script from it" \
    make -s -n -C "$tmp/ctx" BUILD="$tmp/b" "$tmp/b/bin/w3dc" "$tmp/b/bin/w3dc-server" www/js/main.bundle.js >/dev/null
t_check "context: the steps script is in it" test -x "$tmp/ctx/tools/docker-steps.sh"
for d in build content tests tests/browser/node_modules .git; do
    t_check "context: no $d" test ! -e "$tmp/ctx/$d"
done

# ---- the stages' packages ----
build_pkgs=$("$steps" packages build) runtime_pkgs=$("$steps" packages runtime)
unknown= test_only=
for p in $build_pkgs $runtime_pkgs; do
    apt-cache show "$p" >/dev/null 2>&1 || unknown="$unknown $p"
done
for p in $build_pkgs; do
    case " chromium nginx wrk draco libdraco-dev " in *" $p "*) test_only="$test_only $p" ;; esac
done
t_check "packages: all known to apt ($(echo $build_pkgs | wc -w) build, $(echo $runtime_pkgs | wc -w) runtime)${unknown:+; unknown:$unknown}" test -z "$unknown"
t_check "packages: the build stage has no test or benchmark tool${test_only:+ ($test_only)}" test -z "$test_only"

if [ "${W3DC_CONFIG:-release}" != release ]; then
    # The image ships the release build; a sanitize build also loads the
    # sanitizers' runtimes, which no image has.
    t_skip "runtime: its packages provide every library the programs load: this is the ${W3DC_CONFIG} build, the image's is release"
elif [ -x "$W3DC_BIN/w3dc" ] && [ -x "$W3DC_BIN/w3dc-server" ]; then
    # What the runtime packages bring in: them and their dependencies.
    closure=" $(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks \
        --no-replaces --no-enhances $runtime_pkgs 2>/dev/null | grep -v '^ ' | sed 's/:.*//' | sort -u | tr '\n' ' ') "
    missing=
    for lib in $(ldd "$W3DC_BIN/w3dc" "$W3DC_BIN/w3dc-server" | awk '$2 == "=>" && $3 ~ /^\// {print $3}' | sort -u); do
        pkg=$(dpkg -S "$(readlink -f "$lib")" 2>/dev/null | head -n 1 | cut -d: -f1) ||
            pkg=$(dpkg -S "$lib" 2>/dev/null | head -n 1 | cut -d: -f1)
        [ -n "$pkg" ] || pkg=$(dpkg -S "$lib" 2>/dev/null | head -n 1 | cut -d: -f1)
        [[ $closure == *" $pkg "* ]] || missing="$missing $(basename "$lib")($pkg)"
    done
    t_check "runtime: its packages provide every library the programs load${missing:+; not:$missing}" test -z "$missing"
else
    t_skip "runtime libraries: no w3dc and w3dc-server in $W3DC_BIN"
fi

# ---- install into a temporary root and run the CMD ----
if [ ! -x "$W3DC_BIN/w3dc-server" ]; then
    t_skip "install: no w3dc-server in $W3DC_BIN"
    t_summary docker
    exit
fi
mkdir -p "$tmp/content"
object=
if t_have_shared && "$W3DC_BIN/w3dc" pack "$W3DC_SHARED/content/SimpleSkin/SimpleSkin.gltf" \
    -o "$tmp/content/SimpleSkin" >/dev/null 2>&1; then
    object=SimpleSkin
fi
dest=$tmp/root
if BUILD=$(dirname "$W3DC_BIN") CONTENT=$tmp/content "$steps" install "$dest" 2>"$tmp/install.err"; then
    t_pass "install into $dest: $(cd "$dest" && find . -type f | wc -l) files"
else
    t_fail "install: $(head -n 1 "$tmp/install.err")"
fi
for f in usr/local/bin/w3dc usr/local/bin/w3dc-server srv/w3dc/www/index.html \
    srv/w3dc/www/js/three/W3DCLoader.js srv/w3dc/config/w3dc.json; do
    t_check "installed: /$f" test -s "$dest/$f"
done
port=$(t_free_port)
mapfile -t argv < <(python3 -c 'import json, sys; [print(a.replace("0.0.0.0:8080", sys.argv[2])) for a in json.loads(sys.argv[1])]' "$cmd" "127.0.0.1:$port")
(cd "$dest$workdir" && PATH="$dest/usr/local/bin:$PATH" exec "${argv[@]}") >"$tmp/server.log" 2>&1 &
server_pid=$!
t_wait_healthz "http://127.0.0.1:$port" "$server_pid"
code() { curl -s -o "$tmp/body" -w '%{http_code}' "http://127.0.0.1:$port$1"; }
t_check "the installed server, started as the CMD: /healthz 200 ($(tail -n 1 "$tmp/server.log"))" test "$(code /healthz)" = 200
t_check "the installed server: the viewer (/)" test "$(code /)" = 200
t_check "the installed server: /www/js/three/W3DCLoader.js" test "$(code /www/js/three/W3DCLoader.js)" = 200
if [ -n "$object" ]; then
    ids=$(curl -s "http://127.0.0.1:$port/api/objects" |
        python3 -c 'import json, sys; print(" ".join(o["id"] for o in json.load(sys.stdin)["objects"]))')
    t_check "the installed server: the catalog lists the installed content ($ids)" test "$ids" = "$object"
else
    t_skip "installed catalog: no ../shared SimpleSkin to pack"
fi
t_summary docker
