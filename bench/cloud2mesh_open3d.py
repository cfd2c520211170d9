#!/usr/bin/python3
"""Open3D's own Python pipeline for the stages of robus's cloud2mesh, the reference of
bench/cloud2mesh_bench.sh: voxel downsample, RANSAC table plane, the points on the camera's side
of it, the largest DBSCAN cluster, kNN normals oriented toward the camera, screened Poisson,
density pruning, clean-up to a manifold mesh, largest connected component.

Usage: cloud2mesh_open3d.py CLOUD.pcd MESH.ply [--depth 9] [--voxel 0.002] [--knn 30]
       [--threads -1]   (Poisson threads: Open3D's default, every core)
The camera is the PCD's VIEWPOINT (Open3D does not read it; it is parsed here). Prints a JSON
report of stage times on stdout.
"""
import argparse
import json
import sys
import time

import numpy as np
import open3d as o3d


def viewpoint(path):
    with open(path, "rb") as f:
        for raw in f:
            line = raw.decode("ascii", "replace").strip()
            if line.startswith("VIEWPOINT"):
                return np.array([float(v) for v in line.split()[1:4]])
            if line.startswith("DATA"):
                break
    return np.zeros(3)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cloud")
    ap.add_argument("mesh")
    ap.add_argument("--depth", type=int, default=9)
    ap.add_argument("--voxel", type=float, default=0.002)
    ap.add_argument("--knn", type=int, default=30)
    ap.add_argument("--plane-distance", type=float, default=0.004)
    ap.add_argument("--cluster-eps", type=float, default=0.008)
    ap.add_argument("--density-quantile", type=float, default=0.06)
    ap.add_argument("--threads", type=int, default=-1)
    a = ap.parse_args()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    o3d.utility.random.seed(1)
    st = {}
    t_all = time.perf_counter()

    t = time.perf_counter()
    pcd = o3d.io.read_point_cloud(a.cloud)
    camera = viewpoint(a.cloud)
    st["read_s"] = time.perf_counter() - t
    n_input = len(pcd.points)

    t = time.perf_counter()
    pcd = pcd.voxel_down_sample(a.voxel)
    st["downsample_s"] = time.perf_counter() - t

    t = time.perf_counter()
    plane, inliers = pcd.segment_plane(a.plane_distance, 3, 1000)
    n, d = np.array(plane[:3]), plane[3]
    s = np.linalg.norm(n)
    n, d = n / s, d / s
    if n.dot(camera) + d < 0:
        n, d = -n, -d
    pts = np.asarray(pcd.points)
    keep = pts @ n + d > a.plane_distance
    keep[np.asarray(inliers, dtype=int)] = False
    pcd = pcd.select_by_index(np.nonzero(keep)[0])
    labels = np.asarray(pcd.cluster_dbscan(a.cluster_eps, 10, False))
    good = labels[labels >= 0]
    if good.size == 0:
        sys.exit("no object above the table")
    best = np.bincount(good).argmax()
    pcd = pcd.select_by_index(np.nonzero(labels == best)[0])
    st["crop_s"] = time.perf_counter() - t
    n_crop = len(pcd.points)

    t = time.perf_counter()
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(a.knn))
    pcd.orient_normals_towards_camera_location(camera)
    st["normals_s"] = time.perf_counter() - t

    t = time.perf_counter()
    mesh, dens = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pcd, a.depth, 0, 1.1, False, a.threads)
    st["poisson_s"] = time.perf_counter() - t

    t = time.perf_counter()
    dens = np.asarray(dens)
    thr = np.sort(dens)[int(a.density_quantile * (len(dens) - 1))]
    mesh.remove_vertices_by_mask(dens < thr)
    st["prune_s"] = time.perf_counter() - t

    t = time.perf_counter()
    mesh.remove_duplicated_vertices()
    mesh.remove_duplicated_triangles()
    mesh.remove_degenerate_triangles()
    mesh.remove_non_manifold_edges()
    for _ in range(5):
        bad = np.asarray(mesh.get_non_manifold_vertices())
        if bad.size == 0:
            break
        mask = np.zeros(len(mesh.vertices), dtype=bool)
        mask[bad] = True
        mesh.remove_vertices_by_mask(mask)
        mesh.remove_non_manifold_edges()
    cl, count, _ = mesh.cluster_connected_triangles()
    cl, count = np.asarray(cl), np.asarray(count)
    if count.size:
        mesh.remove_triangles_by_mask(cl != count.argmax())
        mesh.remove_unreferenced_vertices()
    mesh.compute_vertex_normals()
    st["cleanup_s"] = time.perf_counter() - t

    t = time.perf_counter()
    o3d.io.write_triangle_mesh(a.mesh, mesh)
    st["write_s"] = time.perf_counter() - t
    report = {"tool": "open3d-python", "open3d": o3d.__version__, "points": {"input": n_input, "cropped": n_crop},
              "vertices": len(mesh.vertices), "triangles": len(mesh.triangles), "stages": st,
              "seconds": time.perf_counter() - t_all}
    json.dump(report, sys.stdout)
    print()


if __name__ == "__main__":
    main()
