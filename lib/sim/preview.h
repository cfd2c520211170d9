#pragma once
// Pictures of the bench for people: a top view of the phantom (shaded skin, rib region and
// bones, costal margin, organ outlines, lesions) and a B-mode frame beside it.
#include <opencv2/core.hpp>
#include <vector>

#include <Eigen/Geometry>

#include "sim/phantom.h"

namespace robus::sim {

struct MapView {
  double px_per_m = 2000.0;  // 2 px/mm
  int margin_px = 40;
};

// Top view: the patient's right (+x) on the image's left (radiological convention), head up.
cv::Mat render_phantom_map(const Phantom& phantom, const MapView& view = {});

// Image coordinates of a phantom point (x, z) in a map made with `view`.
cv::Point2d map_pixel(const Phantom& phantom, const MapView& view, double x, double z);

// Draw a probe footprint (the face's long axis) on the map.
void draw_probe(cv::Mat& map, const Phantom& phantom, const MapView& view, const Eigen::Isometry3d& pose,
                double face_length_m, const cv::Scalar& colour);

// Side by side: the map with the probe, and the frame (grey) scaled to the map's height.
cv::Mat compose_preview(const cv::Mat& map, const cv::Mat& frame, const std::string& caption);

}  // namespace robus::sim
