// cloud2mesh: a surface mesh of the phantom from a stereo point cloud (PCL: downsample, crop,
// normals toward the camera; Open3D: screened Poisson, density pruning, manifold clean-up).
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/crop_box.h"
#include "io/json_schema.h"
#include "io/mesh_io.h"
#include "io/point_cloud.h"
#include "mesh/cloud_to_mesh.h"

using namespace robus;

namespace {

Eigen::Vector3d vec3(const std::vector<double>& v, const std::string& what) {
  if (v.size() != 3) throw UsageError(what + " needs three numbers X,Y,Z");
  return {v[0], v[1], v[2]};
}

}  // namespace

int main(int argc, char** argv) {
  Command cmd("cloud2mesh",
              "Surface mesh of the phantom from a stereo point cloud. PCL: voxel grid, crop (box, or automatic table "
              "removal: RANSAC plane, largest DBSCAN-style cluster), kNN normals toward the camera. Open3D: screened "
              "Poisson, density pruning, manifold clean-up, largest component. The mesh is manifold with boundary, "
              "not watertight; the same cloud and options give the same mesh.");
  auto& cli = cmd.cli();
  std::string input, report_path, crop_json;
  std::vector<double> crop, camera;
  mesh::CloudToMeshOptions o;
  cli.add_option("CLOUD", input, "Point cloud (.pcd or .ply), metres")->required();
  cmd.add_output("Output mesh (.ply, with vertex normals)");
  cli.add_option("--crop", crop, "Crop box XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (m); default: automatic")->delimiter(',');
  cli.add_option("--crop-json", crop_json, "Crop box from a JSON file {\"min\": [x,y,z], \"max\": [x,y,z]}");
  cli.add_option("--voxel", o.voxel_m, "Voxel size for downsampling (m, 0 = none)")->capture_default_str()
      ->check(CLI::Range(0.0, 0.05));
  cli.add_option("--knn", o.knn, "Neighbours for normal estimation")->capture_default_str()->check(CLI::Range(3, 500));
  cli.add_option("--camera", camera, "Camera position X,Y,Z for orienting normals (default: the cloud's viewpoint)")
      ->delimiter(',');
  cli.add_option("--depth", o.depth, "Poisson octree depth")->capture_default_str()->check(CLI::Range(4, 12));
  cli.add_option("--density-quantile", o.density_quantile, "Prune vertices below this density quantile")
      ->capture_default_str()->check(CLI::Range(0.0, 0.9));
  cli.add_option("--report", report_path, "Report JSON (- for stdout)");
  cli.add_option("--seed", o.seed, "Seed of the RANSAC table fit")->capture_default_str();

  return cmd.main(argc, argv, [&] {
    if (cmd.output() == "-") throw UsageError("the mesh is binary PLY: give -o MESH.ply");
    if (file_extension(cmd.output()) != "ply") throw UsageError(cmd.output() + ": the mesh must be a .ply file");
    check_output_writable(cmd.output(), cmd.force());
    if (!report_path.empty()) check_output_writable(report_path, cmd.force());
    if (!crop.empty()) {
      if (crop.size() != 6) throw UsageError("--crop needs XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX");
      o.crop_min = Eigen::Vector3d(crop[0], crop[1], crop[2]);
      o.crop_max = Eigen::Vector3d(crop[3], crop[4], crop[5]);
    } else if (!crop_json.empty()) {
      const io::CropBox box = io::read_crop_box(crop_json);
      o.crop_min = box.min;
      o.crop_max = box.max;
    }
    if (o.crop_min && (o.crop_min->array() >= o.crop_max->array()).any())
      throw UsageError("crop box: every min must be below its max");
    if (!camera.empty()) o.camera = vec3(camera, "--camera");

    const io::PointCloud cloud = io::read_point_cloud(input);
    log::info("read ", cloud.size(), " points from ", input);
    auto result = mesh::cloud_to_mesh(cloud, o, input);
    io::write_mesh_ply(cmd.output(), result.mesh, true, cmd.force(),
                       {"robus cloud2mesh from " + input, "provenance " + provenance().to_json().dump()});
    auto& r = result.report;
    r["input"] = input;
    r["output"] = cmd.output();
    r["provenance"] = provenance().to_json();
    log::info("mesh: ", r["vertices"].get<std::size_t>(), " vertices, ", r["triangles"].get<std::size_t>(),
              " triangles, ", r["boundary_loops"].get<int>(), " boundary loop(s), ", r["seconds"].get<double>(), " s");
    if (!report_path.empty()) io::write_json_output(report_path, r, "cloud2mesh-report", cmd.force());
  });
}
