// Stereo matching to an organized cloud (see stereo_matching.h).
#include "vision/stereo_matching.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/json_schema.h"
#include "io/text_util.h"

namespace robus::vision {
namespace {

void check_options(const StereoMatchOptions& o) {
  if (o.num_disparities < 16 || o.num_disparities % 16 != 0)
    throw UsageError("--num-disparities must be a positive multiple of 16");
  if (o.block_size < 1 || o.block_size % 2 == 0 || o.block_size > 51)
    throw UsageError("--block-size must be odd, 1..51");
  if (o.uniqueness_ratio < 0 || o.uniqueness_ratio > 100) throw UsageError("--uniqueness must be 0..100");
  if (!(o.min_depth_m >= 0.0) || !(o.max_depth_m > o.min_depth_m))
    throw UsageError("--min-depth / --max-depth: need 0 <= min < max");
}

cv::Mat to_gray(const cv::Mat& img) {
  if (img.channels() == 1) return img;
  cv::Mat g;
  cv::cvtColor(img, g, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

cv::Mat to_bgr(const cv::Mat& img) {
  if (img.channels() == 3) return img;
  cv::Mat c;
  cv::cvtColor(img, c, img.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return c;
}

float rgb_float(const std::array<std::uint8_t, 3>& c) {
  const std::uint32_t w = (std::uint32_t(c[0]) << 16) | (std::uint32_t(c[1]) << 8) | std::uint32_t(c[2]);
  float f;
  std::memcpy(&f, &w, 4);
  return f;
}

}  // namespace

StereoCloud compute_stereo_cloud(const cv::Mat& left, const cv::Mat& right, const StereoCalibration& cal,
                                 const StereoMatchOptions& o) {
  check_options(o);
  if (left.size() != cal.image_size || right.size() != cal.image_size)
    throw std::invalid_argument("stereo images must have the calibration's size");
  if (left.depth() != CV_8U || right.depth() != CV_8U) throw std::invalid_argument("stereo images must be 8-bit");
  const cv::Size size = cal.image_size;

  // 1. Rectification.
  cv::Mat m1x, m1y, m2x, m2y, lrect, rrect;
  cv::initUndistortRectifyMap(cal.left.K, cal.left.D, cal.R1, cal.P1, size, CV_32FC1, m1x, m1y);
  cv::initUndistortRectifyMap(cal.right.K, cal.right.D, cal.R2, cal.P2, size, CV_32FC1, m2x, m2y);
  const cv::Mat lbgr = to_bgr(left);
  cv::remap(lbgr, lrect, m1x, m1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(to_gray(right), rrect, m2x, m2y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  const cv::Mat lgray = to_gray(lrect);

  // 2. Semi-global matching, both ways (the right view's disparity from the mirrored pair).
  const int cn = 1, bs = o.block_size;
  auto sgbm = cv::StereoSGBM::create(o.min_disparity, o.num_disparities, bs, 8 * cn * bs * bs, 32 * cn * bs * bs,
                                     -1, 63, o.uniqueness_ratio, o.speckle_window, o.speckle_range,
                                     cv::StereoSGBM::MODE_SGBM);
  cv::Mat dl16, dr16, lflip, rflip;
  sgbm->compute(lgray, rrect, dl16);
  const bool lr = o.lr_max_diff_px >= 0.0;
  if (lr) {
    cv::flip(rrect, lflip, 1);
    cv::flip(lgray, rflip, 1);
    cv::Mat dflip;
    sgbm->compute(lflip, rflip, dflip);
    cv::flip(dflip, dr16, 1);
  }
  // The texture: the grey-level standard deviation over the matching window.
  cv::Mat stddev;
  if (o.min_texture > 0.0) {
    cv::Mat f, mean, mean2;
    lgray.convertTo(f, CV_32F);
    cv::boxFilter(f, mean, CV_32F, cv::Size(bs, bs));
    cv::boxFilter(f.mul(f), mean2, CV_32F, cv::Size(bs, bs));
    cv::sqrt(cv::max(mean2 - mean.mul(mean), 0.0), stddev);
  }

  // 3. Filters.
  StereoCloud out;
  out.width = size.width;
  out.height = size.height;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  out.disparity = cv::Mat(size, CV_32F, cv::Scalar(nan));
  const int invalid16 = (o.min_disparity - 1) * 16;
  for (int y = 0; y < size.height; ++y) {
    const short* dl = dl16.ptr<short>(y);
    float* dout = out.disparity.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      if (dl[x] <= invalid16 || dl[x] <= 0) {
        ++out.no_match;
        continue;
      }
      const float d = dl[x] / 16.0f;
      if (lr) {
        const int xr = static_cast<int>(std::lround(x - d));
        const short r = xr >= 0 ? dr16.at<short>(y, xr) : invalid16;
        if (r <= invalid16 || r <= 0 || std::abs(r / 16.0f - d) > o.lr_max_diff_px) {
          ++out.left_right;
          continue;
        }
      }
      if (o.min_texture > 0.0 && stddev.at<float>(y, x) < o.min_texture) {
        ++out.low_texture;
        continue;
      }
      dout[x] = d;
    }
  }

  // 4. Colours from the rectified left image, the reprojection.
  const std::size_t n = static_cast<std::size_t>(size.width) * static_cast<std::size_t>(size.height);
  out.colors.assign(n, {0, 0, 0});
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const cv::Vec3b bgr = lrect.at<cv::Vec3b>(y, x);
      out.colors[static_cast<std::size_t>(y) * size.width + x] = {bgr[2], bgr[1], bgr[0]};
    }
  reproject_disparity(out, cal, o);
  return out;
}

void reproject_disparity(StereoCloud& out, const StereoCalibration& cal, const StereoMatchOptions& o) {
  const cv::Size size(out.width, out.height);
  if (out.disparity.size() != size || out.disparity.type() != CV_32F)
    throw std::invalid_argument("reproject_disparity: the disparity must be CV_32F of the cloud's size");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Reprojection (rectified left frame), back into the left camera's frame.
  cv::Mat xyz, disp_for_3d;
  out.disparity.copyTo(disp_for_3d);
  disp_for_3d.setTo(0.0f, out.disparity != out.disparity);  // NaN -> 0 (reprojected, then dropped)
  cv::reprojectImageTo3D(disp_for_3d, xyz, cal.Q, false, CV_32F);
  Eigen::Matrix3d R1;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R1(r, c) = cal.R1.at<double>(r, c);
  const Eigen::Matrix3f rect_to_left = R1.transpose().cast<float>();
  const std::size_t n = static_cast<std::size_t>(size.width) * static_cast<std::size_t>(size.height);
  out.points.assign(n, Eigen::Vector3f(nan, nan, nan));
  out.valid = 0;
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * size.width + x;
      if (std::isnan(out.disparity.at<float>(y, x))) continue;
      const cv::Vec3f p = xyz.at<cv::Vec3f>(y, x);
      // Q's sign convention: positive depth in front of the camera for a positive baseline.
      if (!std::isfinite(p[2]) || p[2] < o.min_depth_m || p[2] > o.max_depth_m) {
        ++out.out_of_range;
        out.disparity.at<float>(y, x) = nan;
        continue;
      }
      out.points[i] = rect_to_left * Eigen::Vector3f(p[0], p[1], p[2]);
      ++out.valid;
    }
  }
}

StereoCloud stereo_cloud_from_files(const std::string& left_path, const std::string& right_path,
                                    const StereoCalibration& cal, const StereoMatchOptions& o) {
  check_options(o);
  auto load = [&](const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "cannot open (no such file)");
    cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    if (img.empty()) throw InputError(path, "not an image OpenCV can read");
    if (img.size() != cal.image_size)
      throw InputError(path, "image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                                 ", the calibration's is " + std::to_string(cal.image_size.width) + "x" +
                                 std::to_string(cal.image_size.height));
    return img;
  };
  const cv::Mat l = load(left_path), r = load(right_path);
  return compute_stereo_cloud(l, r, cal, o);
}

io::PointCloud dense_cloud(const StereoCloud& c) {
  io::PointCloud out;
  out.points.reserve(c.valid);
  out.colors.reserve(c.valid);
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    if (!std::isfinite(c.points[i].x())) continue;
    out.points.push_back(c.points[i]);
    out.colors.push_back(c.colors[i]);
  }
  out.has_viewpoint = true;  // the left camera
  out.viewpoint_position = c.camera_to_frame.translation();
  out.viewpoint_orientation = Eigen::Quaterniond(c.camera_to_frame.linear()).normalized();
  return out;
}

void transform_cloud(StereoCloud& c, const Eigen::Isometry3d& T) {
  const Eigen::Isometry3f Tf = T.cast<float>();
  for (auto& p : c.points)
    if (std::isfinite(p.x())) p = Tf * p;
  c.camera_to_frame = T * c.camera_to_frame;
}

Eigen::Isometry3d read_camera_transform(const std::string& path) {
  const nlohmann::json j = io::read_json_file(path);
  const char* key = !j.is_object()                       ? "camera_to_frame"
                    : j.contains("camera_to_base")         ? "camera_to_base"
                    : j.contains("left_camera_to_phantom") ? "left_camera_to_phantom"  // a simulated rig's truth
                                                           : "camera_to_frame";
  if (!j.is_object() || !j.contains(key)) {
    if (j.is_object() && j.contains("camera_to_gripper"))
      throw InputError(path, "an eye-in-hand result (camera_to_gripper) needs the arm's pose at capture: "
                             "give {\"camera_to_frame\": 4x4} = gripper_to_base * camera_to_gripper");
    throw InputError(path, "has no camera_to_base or camera_to_frame (4x4)");
  }
  const auto& m = j[key];
  Eigen::Matrix4d M;
  if (!m.is_array() || m.size() != 4) throw InputError(path, std::string(key) + ": not a 4x4 matrix");
  for (int r = 0; r < 4; ++r) {
    if (!m[r].is_array() || m[r].size() != 4) throw InputError(path, std::string(key) + ": not a 4x4 matrix");
    for (int k = 0; k < 4; ++k) {
      if (!m[r][k].is_number()) throw InputError(path, std::string(key) + ": not a number");
      M(r, k) = m[r][k].get<double>();
    }
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw InputError(path, std::string(key) + ": not a rigid transform");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

void write_organized_pcd(const std::string& path, const StereoCloud& c, const std::string& comment, bool force) {
  if (path == "-") throw UsageError("-o -: a point cloud cannot go to stdout");
  if (file_extension(path) != "pcd") throw UsageError(path + ": an organized cloud is written as .pcd");
  const std::size_t n = static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height);
  if (c.points.size() != n || c.colors.size() != n) throw std::invalid_argument("organized cloud of the wrong size");
  std::string out = "# .PCD v0.7 - Point Cloud Data file format\n";
  for (const auto& line : io::text::split_lines(comment)) out += line.empty() ? "#\n" : "# " + line + "\n";
  out += "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n";
  out += "WIDTH " + std::to_string(c.width) + "\nHEIGHT " + std::to_string(c.height) + "\n";
  const Eigen::Quaterniond q(c.camera_to_frame.linear());
  const Eigen::Vector3d t = c.camera_to_frame.translation();
  std::string vp;
  for (double v : {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()}) {
    char b[32];
    std::snprintf(b, sizeof b, "%.9g", v);
    vp += (vp.empty() ? "" : " ") + std::string(b);
  }
  out += "VIEWPOINT " + vp + "\nPOINTS " + std::to_string(n) + "\nDATA binary\n";
  out.reserve(out.size() + n * 16);
  for (std::size_t i = 0; i < n; ++i) {
    io::text::append_binary(out, c.points[i].x());
    io::text::append_binary(out, c.points[i].y());
    io::text::append_binary(out, c.points[i].z());
    io::text::append_binary(out, rgb_float(c.colors[i]));
  }
  write_text_output(path, out, force);
}

}  // namespace robus::vision
