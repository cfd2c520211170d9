#!/usr/bin/python3
"""Distance of a mesh's vertices to the phantom's true skin (phantom-sim truth --mesh SKIN.ply) on
the supported region of tests/test_mesh_cloud_to_mesh.cpp (the top skin, away from the cut end
faces and the table junction: |z| <= half_length - 5 mm, y >= 10 mm). Prints JSON in mm.

Usage: mesh_to_truth.py MESH.ply SKIN.ply [--half-length 0.175]
"""
import argparse
import json

import numpy as np
import open3d as o3d

ap = argparse.ArgumentParser()
ap.add_argument("mesh")
ap.add_argument("skin")
ap.add_argument("--half-length", type=float, default=0.175)
a = ap.parse_args()
mesh = o3d.io.read_triangle_mesh(a.mesh)
skin = o3d.t.geometry.TriangleMesh.from_legacy(o3d.io.read_triangle_mesh(a.skin))
scene = o3d.t.geometry.RaycastingScene()
scene.add_triangles(skin)
v = np.asarray(mesh.vertices)
v = v[(np.abs(v[:, 2]) <= a.half_length - 0.005) & (v[:, 1] >= 0.01)]
d = np.sort(scene.compute_distance(o3d.core.Tensor(v.astype(np.float32))).numpy().astype(float)) * 1e3
print(json.dumps({"vertices": int(len(d)), "mean_mm": round(float(d.mean()), 4),
                  "p95_mm": round(float(d[int(0.95 * (len(d) - 1))]), 4), "max_mm": round(float(d[-1]), 4)}))
