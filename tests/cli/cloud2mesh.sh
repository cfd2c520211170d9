# cloud2mesh end to end on a small phantom cloud, and refusals of malformed clouds.
source "$(dirname "$0")/lib.sh"
C="$BIN/cloud2mesh"
"$BIN/phantom-sim" cloud -o "$WORK/cloud.pcd" --width 320 --height 240 -q && pass || fail "phantom cloud"
"$C" "$WORK/cloud.pcd" -o "$WORK/mesh.ply" --depth 8 --report "$WORK/r.json" -q && pass || fail "cloud2mesh run"
/usr/bin/python3 - "$WORK/r.json" "$WORK/mesh.ply" <<'PY' && pass || fail "report and mesh"
import json, sys
r = json.load(open(sys.argv[1]))
for k in ["vertices", "triangles", "components", "boundary_loops", "edge_manifold", "vertex_manifold", "watertight", "seconds"]:
    assert k in r, k
assert r["components"] == 1 and r["edge_manifold"] and r["vertex_manifold"] and not r["watertight"], r
assert r["boundary_loops"] >= 1 and r["vertices"] > 1000
head = open(sys.argv[2], "rb").read(600).split(b"end_header")[0].decode()
assert "element vertex %d" % r["vertices"] in head and "property float nx" in head and "element face" in head, head
PY
# The same cloud gives the same mesh, byte for byte apart from the provenance comment, with a core
# busy too (every OpenMP region runs on one thread).
yes > /dev/null &
BUSY=$!
"$C" "$WORK/cloud.pcd" -o "$WORK/mesh-again.ply" --depth 8 -q
kill "$BUSY"; wait "$BUSY" 2>/dev/null
/usr/bin/python3 - "$WORK/mesh.ply" "$WORK/mesh-again.ply" <<'PY' && pass || fail "same mesh twice"
import sys
def body(path):
    data = open(path, "rb").read()
    head, rest = data.split(b"end_header\n", 1)
    return [l for l in head.split(b"\n") if not l.startswith(b"comment")], rest
a, b = body(sys.argv[1]), body(sys.argv[2])
assert a == b, "the meshes differ"
assert len(a[1]) > 10000
PY
# A PLY cloud and an explicit crop box give a mesh too.
"$BIN/phantom-sim" cloud -o "$WORK/cloud.ply" --width 320 --height 240 -q
"$C" "$WORK/cloud.ply" -o "$WORK/mesh2.ply" --depth 8 --crop -0.16,0.005,-0.176,0.16,0.2,0.176 -q && pass || fail "crop box"

# Malformed clouds: exit 2, file named, no output.
printf '' > "$WORK/empty.pcd"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nend_header\n0 0\n1 1\n2 2\n' > "$WORK/noz.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 nan\n1 1 1\n' > "$WORK/nan.ply"
printf 'plx\nformat ascii 1.0\nend_header\n' > "$WORK/header.ply"
head -c 2000 "$WORK/cloud.pcd" > "$WORK/trunc.pcd"
expect_exit 2 "$WORK/o1.ply" "empty.pcd" -- "$C" "$WORK/empty.pcd" -o "$WORK/o1.ply"
expect_exit 2 "$WORK/o2.ply" "noz.ply" -- "$C" "$WORK/noz.ply" -o "$WORK/o2.ply"
expect_exit 2 "$WORK/o3.ply" "nan.ply" -- "$C" "$WORK/nan.ply" -o "$WORK/o3.ply"
expect_exit 2 "$WORK/o4.ply" "header.ply" -- "$C" "$WORK/header.ply" -o "$WORK/o4.ply"
expect_exit 2 "$WORK/o5.ply" "trunc.pcd" -- "$C" "$WORK/trunc.pcd" -o "$WORK/o5.ply"
expect_exit 2 "$WORK/o6.ply" "--crop needs" -- "$C" "$WORK/cloud.pcd" -o "$WORK/o6.ply" --crop 1,2,3
expect_exit 2 "$WORK/o7.obj" "must be a .ply" -- "$C" "$WORK/cloud.pcd" -o "$WORK/o7.obj"
echo '{"min": [0, 0]}' > "$WORK/box.json"
expect_exit 2 "$WORK/o8.ply" "box.json: does not match schema crop-box" -- "$C" "$WORK/cloud.pcd" -o "$WORK/o8.ply" --crop-json "$WORK/box.json"
finish
