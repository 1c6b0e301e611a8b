# Small synthetic content for the server suites (integration, nginx, load, faults):
# meshes as SC3DMC-RAW text for `w3dc encode`, and packages that name them.
# Source it; W3DC must be the w3dc binary.

cube_raw() {  # a unit cube, the shape of the reference vectors' a2_cube
    printf 'SC3DMC-RAW 1\nncoord 8\nnnormal 0\nntri 12\nnfloat 0\nnint 0\nindexbuffer 0\ncoords\n'
    printf '0 0 0\n0 0 1\n0 1 0\n0 1 1\n1 0 0\n1 0 1\n1 1 0\n1 1 %s\n' "${1:-1}"
    printf 'triangles\n0 1 3\n0 3 2\n4 6 7\n4 7 5\n0 4 5\n0 5 1\n2 3 7\n2 7 6\n0 2 6\n0 6 4\n1 5 7\n1 7 3\nend\n'
}

grid_raw() {  # an N x N grid of quads: (N+1)^2 vertices, 2 N^2 triangles
    python3 - "$1" <<'EOF'
import sys
n = int(sys.argv[1])
v = n + 1
print("SC3DMC-RAW 1\nncoord %d\nnnormal 0\nntri %d\nnfloat 0\nnint 0\nindexbuffer 0\ncoords" % (v * v, 2 * n * n))
for j in range(v):
    for i in range(v):
        print("%d %d %g" % (i, j, ((i * 7 + j * 13) % 17) / 4.0))
print("triangles")
for j in range(n):
    for i in range(n):
        a = j * v + i
        print(a, a + 1, a + v + 1)
        print(a, a + v + 1, a + v)
print("end")
EOF
}

package() {  # package DIR ID MESH [TEXTURE]
    local tex='"texture": null'
    [ -n "${4:-}" ] && tex="\"texture\": \"$4\""
    cat >"$1/$2.json" <<EOF
{"object": {"name": "$2 object", "shapes": [{"filename": "$3",
  "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
  "materials": [{$tex, "diffuse": [0.5, 0.5, 0.5]}]}]}}
EOF
}

# make_mesh_package DIR ID RAW-FUNCTION [ARGS]: DIR/ID/ID.json and ID.s3d.
make_mesh_package() {
    local dir=$1/$2
    mkdir -p "$dir"
    "$3" "${@:4}" >"$dir/$2.raw.txt"
    "$W3DC" encode "$dir/$2.raw.txt" -o "$dir/$2.s3d" >/dev/null
    rm "$dir/$2.raw.txt"
    package "$dir" "$2" "$2.s3d"
}
