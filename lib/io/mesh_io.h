#pragma once
// Triangle meshes as PLY files (ascii or binary_little_endian), readable by Open3D and MeshLab.
//
// Written layout: element vertex with x y z float and, when the mesh has normals, nx ny nz
// float; element face with `property list uchar int vertex_indices`; optional comment lines
// (e.g. the provenance JSON). The reader also accepts double coordinates, `vertex_index`,
// any integer list types and binary_big_endian; quads are split into two triangles, larger
// polygons are refused. Every problem is an InputError naming the file.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace robus::io {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;   // m
  std::vector<Eigen::Vector3d> normals;    // per vertex; empty or one per vertex
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside
};

// Throws InputError(path, problem) for an empty mesh, non-finite vertices or normals, a normal
// count that does not match the vertices, or triangle indices out of range.
void validate_mesh(const std::string& path, const TriangleMesh& mesh);

// Area-weighted vertex normals (unit; `fallback` for vertices in no or only degenerate faces),
// oriented like the triangles (counter-clockwise = outward).
std::vector<Eigen::Vector3d> vertex_normals(const std::vector<Eigen::Vector3d>& vertices,
                                            const std::vector<Eigen::Vector3i>& triangles,
                                            const Eigen::Vector3d& fallback = Eigen::Vector3d::UnitZ());

// `comments`: header comment lines (a string with line breaks becomes several lines).
void write_mesh_ply(const std::string& path, const TriangleMesh& mesh, bool binary = true,
                    bool force = false, const std::vector<std::string>& comments = {});

// Reads a PLY mesh; the header comments are returned through `comments` when given.
TriangleMesh read_mesh_ply(const std::string& path, std::vector<std::string>* comments = nullptr);

}  // namespace robus::io
