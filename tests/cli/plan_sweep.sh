# plan-sweep on the phantom's true skin and on a cloud2mesh mesh; refusals of bad meshes.
source "$(dirname "$0")/lib.sh"
P="$BIN/plan-sweep"
"$BIN/phantom-sim" truth -o "$WORK/truth.json" --mesh "$WORK/skin.ply" -q && pass || fail "true skin"

"$P" geodesic "$WORK/skin.ply" --from 100 --to 60000 -o "$WORK/g.json" -q && pass || fail "geodesic"
/usr/bin/python3 - "$WORK/g.json" <<'PY' && pass || fail "geodesic figures"
import json, math, sys
g = json.load(open(sys.argv[1]))
pts = g["points"]
L = sum(math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1))
assert abs(L - g["length_m"]) < 1e-9 * max(1, L), (L, g["length_m"])
assert g["length_m"] < g["dijkstra_length_m"] and g["converged"]
PY
"$P" serpentine "$WORK/skin.ply" --axis sagittal --width 0.045 -o "$WORK/path.json" --preview "$WORK/p.png" -q && pass || fail "serpentine"
"$P" serpentine "$WORK/skin.ply" --axis transverse --width 0.045 --speed 0.02 --contact-force 12 -o "$WORK/path_t.json" -q && pass || fail "transverse"
/usr/bin/python3 - "$WORK/path.json" "$WORK/path_t.json" <<'PY' && pass || fail "path figures"
import json, math, sys
for f, speed, force in [(sys.argv[1], 0.01, 15.0), (sys.argv[2], 0.02, 12.0)]:
    p = json.load(open(f))
    assert p["format"] == "robus-path" and p["inputs"]["width_m"] == 0.045
    w = p["waypoints"]
    assert all(x["force_N"] == force for x in w)
    assert all(abs(sum(q * q for q in x["orientation_wxyz"]) - 1) < 1e-9 for x in w)
    assert abs(p["duration_s"] - p["length_m"] / speed) < 1e-6
    assert all(w[i + 1]["t_s"] > w[i]["t_s"] for i in range(len(w) - 1))
    kinds = [l["kind"] for l in p["legs"]]
    assert kinds[0] == "lateral" and kinds[1] == "connecting"
PY
file "$WORK/p.png" | grep -q PNG && pass || fail "preview"

# Bad meshes and usage.
printf 'ply\nformat ascii 1.0\nelement vertex 0\nelement face 0\nend_header\n' > "$WORK/empty.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n' > "$WORK/nan.ply"
# Three triangles on one edge: non-manifold.
printf 'ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 1 0 3\n3 0 1 4\n' > "$WORK/nonmanifold.ply"
printf 'ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n' > "$WORK/header.ply"
expect_exit 2 "$WORK/o1.json" "empty.ply" -- "$P" serpentine "$WORK/empty.ply" -o "$WORK/o1.json"
expect_exit 2 "$WORK/o2.json" "nan.ply" -- "$P" serpentine "$WORK/nan.ply" -o "$WORK/o2.json"
expect_exit 2 "$WORK/o3.json" "nonmanifold.ply: mesh has non-manifold edges" -- "$P" serpentine "$WORK/nonmanifold.ply" -o "$WORK/o3.json"
expect_exit 2 "$WORK/o4.json" "header.ply" -- "$P" geodesic "$WORK/header.ply" --from 0 --to 1 -o "$WORK/o4.json"
expect_exit 2 "$WORK/o5.json" "out of range" -- "$P" geodesic "$WORK/skin.ply" --from 0 --to 99999999 -o "$WORK/o5.json"
expect_exit 2 "$WORK/o6.json" "wider than the mesh" -- "$P" serpentine "$WORK/skin.ply" --width 0.9 -o "$WORK/o6.json"
expect_exit 2 "$WORK/o7.json" "axis" -- "$P" serpentine "$WORK/skin.ply" --axis diagonal -o "$WORK/o7.json"
finish
