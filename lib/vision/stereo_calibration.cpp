// Stereo calibration (see stereo_calibration.h): board detection, OpenCV's calibrateCamera and
// stereoCalibrate, rectification, and the calibration's JSON and OpenCV FileStorage forms.
#include "vision/stereo_calibration.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/json_schema.h"

namespace robus::vision {
namespace {

// The ids, in OpenCV's enumeration order, of the predefined dictionaries DICT_{4..7}X{..}_{50..1000}.
int dictionary_id(const std::string& name) {
  static const std::map<std::string, int> ids = [] {
    std::map<std::string, int> m;
    int id = 0;
    for (int bits = 4; bits <= 7; ++bits)
      for (int n : {50, 100, 250, 1000})
        m["DICT_" + std::to_string(bits) + "X" + std::to_string(bits) + "_" + std::to_string(n)] = id++;
    m["DICT_ARUCO_ORIGINAL"] = id;
    return m;
  }();
  const auto it = ids.find(name);
  if (it == ids.end())
    throw UsageError("--dictionary: unknown ArUco dictionary '" + name +
                     "' (DICT_4X4_50 ... DICT_7X7_1000, DICT_ARUCO_ORIGINAL)");
  return it->second;
}

cv::Mat read_gray(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "cannot open (no such file)");
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw InputError(path, "not an image OpenCV can read");
  return img;
}

// Board corners seen in one image: ids index the board's corner list (chessboard: all, in order).
struct Detection {
  bool found = false;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
};

Detection detect_chessboard(const cv::Mat& gray, const BoardSpec& b, int subpix_half_window) {
  Detection d;
  const cv::Size size(b.cols, b.rows);
  d.found = cv::findChessboardCorners(gray, size, d.corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!d.found) return d;
  // The refinement window must not reach the neighbouring corners: at most ~0.45 of the smallest
  // corner spacing in the image (a board far away), at most OpenCV's usual 11 px half-size.
  double spacing = 1e9;
  for (int r = 0; r < b.rows; ++r)
    for (int c = 0; c + 1 < b.cols; ++c)
      spacing = std::min(spacing, static_cast<double>(cv::norm(d.corners[r * b.cols + c + 1] - d.corners[r * b.cols + c])));
  const int half = subpix_half_window > 0 ? subpix_half_window : std::clamp(static_cast<int>(0.45 * spacing), 2, 11);
  cv::cornerSubPix(gray, d.corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
  d.ids.resize(d.corners.size());
  for (std::size_t i = 0; i < d.ids.size(); ++i) d.ids[i] = static_cast<int>(i);
  return d;
}

Detection detect_charuco(const cv::Mat& gray, const cv::Ptr<cv::aruco::CharucoBoard>& board) {
  Detection d;
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(gray, board->dictionary, marker_corners, marker_ids);
  if (marker_ids.empty()) return d;
  cv::Mat corners, ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, board, corners, ids);
  if (ids.total() < 6) return d;
  for (int i = 0; i < static_cast<int>(ids.total()); ++i) {
    d.ids.push_back(ids.at<int>(i));
    d.corners.push_back(corners.at<cv::Point2f>(i));
  }
  d.found = true;
  return d;
}

nlohmann::json mat_json(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  auto rows = nlohmann::json::array();
  for (int r = 0; r < d.rows; ++r) {
    auto row = nlohmann::json::array();
    for (int c = 0; c < d.cols; ++c) row.push_back(d.at<double>(r, c));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json vec_json(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  auto v = nlohmann::json::array();
  for (std::size_t i = 0; i < d.total(); ++i) v.push_back(d.at<double>(static_cast<int>(i)));
  return v;
}

nlohmann::json rect_json(const cv::Rect& r) { return {r.x, r.y, r.width, r.height}; }

cv::Mat json_mat(const nlohmann::json& j, int rows, int cols, const std::string& path, const std::string& key) {
  if (!j.is_array() || static_cast<int>(j.size()) != rows) throw InputError(path, key + ": expected " + std::to_string(rows) + " rows");
  cv::Mat m(rows, cols, CV_64F);
  for (int r = 0; r < rows; ++r) {
    if (!j[r].is_array() || static_cast<int>(j[r].size()) != cols)
      throw InputError(path, key + ": expected " + std::to_string(cols) + " columns");
    for (int c = 0; c < cols; ++c) {
      if (!j[r][c].is_number()) throw InputError(path, key + ": not a number");
      m.at<double>(r, c) = j[r][c].get<double>();
      if (!std::isfinite(m.at<double>(r, c))) throw InputError(path, key + ": not finite");
    }
  }
  return m;
}

cv::Mat json_vec(const nlohmann::json& j, const std::string& path, const std::string& key) {
  if (!j.is_array() || j.empty()) throw InputError(path, key + ": expected a non-empty array");
  cv::Mat m(1, static_cast<int>(j.size()), CV_64F);
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) throw InputError(path, key + ": not a finite number");
    m.at<double>(static_cast<int>(i)) = j[i].get<double>();
  }
  return m;
}

void check_shape(const cv::Mat& m, int rows, int cols, const std::string& path, const char* key) {
  if (m.empty() || m.rows * m.cols != rows * cols || (cols > 1 && (m.rows != rows || m.cols != cols)))
    throw InputError(path, std::string(key) + ": missing or not " + std::to_string(rows) + "x" + std::to_string(cols));
  cv::Mat d;
  m.convertTo(d, CV_64F);
  if (!cv::checkRange(d)) throw InputError(path, std::string(key) + ": not finite");
}

}  // namespace

double StereoCalibration::baseline_m() const { return T.empty() ? 0.0 : cv::norm(T); }

int StereoCalibration::pairs_used() const {
  return static_cast<int>(std::count_if(pairs.begin(), pairs.end(), [](const CalibrationPair& p) { return p.used; }));
}

BoardPattern parse_board_pattern(const std::string& name) {
  if (name == "chessboard") return BoardPattern::kChessboard;
  if (name == "charuco") return BoardPattern::kCharuco;
  throw UsageError("--pattern: '" + name + "' is not chessboard or charuco");
}

const char* board_pattern_name(BoardPattern p) { return p == BoardPattern::kCharuco ? "charuco" : "chessboard"; }

StereoCalibration calibrate_stereo(const std::vector<std::string>& left, const std::vector<std::string>& right,
                                   const StereoCalibrationOptions& o,
                                   const std::function<void(const std::string&)>& warn) {
  const BoardSpec& b = o.board;
  if (left.size() != right.size())
    throw UsageError("--left has " + std::to_string(left.size()) + " images and --right " +
                     std::to_string(right.size()) + ": they must pair up");
  if (left.empty()) throw UsageError("no image pairs given (--left, --right)");
  if (b.cols < 2 || b.rows < 2) throw UsageError("--cols and --rows must be at least 2");
  if (!(b.square_m > 0.0) || !std::isfinite(b.square_m)) throw UsageError("--square must be a positive length (m)");
  if (o.min_pairs < 1) throw UsageError("--min-pairs must be at least 1");

  cv::Ptr<cv::aruco::CharucoBoard> charuco;
  if (b.pattern == BoardPattern::kCharuco) {
    const double marker = b.marker_m > 0.0 ? b.marker_m : 0.75 * b.square_m;
    if (marker >= b.square_m) throw UsageError("--marker must be smaller than --square");
    charuco = cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_m), static_cast<float>(marker),
                                              cv::aruco::getPredefinedDictionary(dictionary_id(b.dictionary)));
  }
  // The board's corner positions (board frame, m), by corner id.
  std::vector<cv::Point3f> board_points;
  if (charuco) {
    board_points = charuco->chessboardCorners;
  } else {
    for (int r = 0; r < b.rows; ++r)
      for (int c = 0; c < b.cols; ++c)
        board_points.emplace_back(static_cast<float>(c * b.square_m), static_cast<float>(r * b.square_m), 0.0f);
  }

  StereoCalibration out;
  out.board = b;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image_l, image_r;
  std::vector<std::size_t> used_index;
  for (std::size_t i = 0; i < left.size(); ++i) {
    CalibrationPair pair;
    pair.left = left[i];
    pair.right = right[i];
    const cv::Mat gl = read_gray(left[i]), gr = read_gray(right[i]);
    if (out.image_size.empty()) out.image_size = gl.size();
    if (gl.size() != out.image_size)
      throw InputError(left[i], "image is " + std::to_string(gl.cols) + "x" + std::to_string(gl.rows) + ", the first is " +
                                    std::to_string(out.image_size.width) + "x" + std::to_string(out.image_size.height));
    if (gr.size() != out.image_size)
      throw InputError(right[i], "image is " + std::to_string(gr.cols) + "x" + std::to_string(gr.rows) + ", the first is " +
                                     std::to_string(out.image_size.width) + "x" + std::to_string(out.image_size.height));
    const Detection dl = charuco ? detect_charuco(gl, charuco) : detect_chessboard(gl, b, o.subpix_half_window);
    const Detection dr = charuco ? detect_charuco(gr, charuco) : detect_chessboard(gr, b, o.subpix_half_window);
    if (!dl.found || !dr.found) {
      pair.reason = !dl.found && !dr.found ? "board not found in either image"
                    : !dl.found            ? "board not found in the left image"
                                           : "board not found in the right image";
    }
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> pl, pr;
    if (pair.reason.empty()) {
      // Corners seen in both images (all of them for a chessboard).
      // A chessboard's corners may come in reversed order (the board turned by 180 degrees looks the
      // same): put the right image's in the left's order (both run the same way across the board).
      Detection drr = dr;
      if (!charuco) {
        const cv::Point2f al = dl.corners.back() - dl.corners.front(), ar = dr.corners.back() - dr.corners.front();
        if (al.dot(ar) < 0.0f) std::reverse(drr.corners.begin(), drr.corners.end());
      }
      std::map<int, cv::Point2f> right_by_id;
      for (std::size_t k = 0; k < drr.ids.size(); ++k) right_by_id[drr.ids[k]] = drr.corners[k];
      for (std::size_t k = 0; k < dl.ids.size(); ++k) {
        const auto it = right_by_id.find(dl.ids[k]);
        if (it == right_by_id.end() || dl.ids[k] < 0 || dl.ids[k] >= static_cast<int>(board_points.size())) continue;
        obj.push_back(board_points[static_cast<std::size_t>(dl.ids[k])]);
        pl.push_back(dl.corners[k]);
        pr.push_back(it->second);
      }
      if (obj.size() < 6) pair.reason = "fewer than 6 board corners seen in both images";
    }
    if (!pair.reason.empty()) {
      const std::string which = pair.reason == "board not found in the right image" ? right[i] : left[i];
      if (o.strict) throw InputError(which, pair.reason + " (pair " + left[i] + " " + right[i] + "; --strict)");
      if (warn) warn("skipping pair " + left[i] + " " + right[i] + ": " + pair.reason);
    } else {
      pair.used = true;
      pair.corners = static_cast<int>(obj.size());
      object.push_back(obj);
      image_l.push_back(pl);
      image_r.push_back(pr);
      used_index.push_back(out.pairs.size());
    }
    out.pairs.push_back(pair);
  }
  if (static_cast<int>(object.size()) < o.min_pairs) {
    std::string missing;
    for (const auto& p : out.pairs)
      if (!p.used) missing += (missing.empty() ? "" : ", ") + p.left + " / " + p.right + " (" + p.reason + ")";
    throw InputError(left.front(), "only " + std::to_string(object.size()) + " of " + std::to_string(left.size()) +
                                       " pairs show the board, at least " + std::to_string(o.min_pairs) +
                                       " are needed (--min-pairs); not found: " + missing);
  }

  std::vector<cv::Mat> rv, tv;
  out.left.K = cv::Mat::eye(3, 3, CV_64F);
  out.right.K = cv::Mat::eye(3, 3, CV_64F);
  out.left.D = cv::Mat::zeros(1, 5, CV_64F);
  out.right.D = cv::Mat::zeros(1, 5, CV_64F);
  out.left.rms_alone_px = cv::calibrateCamera(object, image_l, out.image_size, out.left.K, out.left.D, rv, tv);
  out.right.rms_alone_px = cv::calibrateCamera(object, image_r, out.image_size, out.right.K, out.right.D, rv, tv);
  cv::Mat per_view;
  out.rms_reprojection_px = cv::stereoCalibrate(
      object, image_l, image_r, out.left.K, out.left.D, out.right.K, out.right.D, out.image_size, out.R, out.T, out.E,
      out.F, per_view, cv::CALIB_USE_INTRINSIC_GUESS,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-6));
  if (!std::isfinite(out.rms_reprojection_px) || !cv::checkRange(out.left.K) || !cv::checkRange(out.right.K))
    throw RuntimeFailure("stereo calibration did not converge (non-finite result)");
  per_view.convertTo(per_view, CV_64F);
  for (std::size_t k = 0; k < used_index.size(); ++k) {
    auto& p = out.pairs[used_index[k]];
    p.rms_left_px = per_view.at<double>(static_cast<int>(k), 0);
    p.rms_right_px = per_view.at<double>(static_cast<int>(k), 1);
  }
  rectify(out);
  return out;
}

void rectify(StereoCalibration& c) {
  cv::stereoRectify(c.left.K, c.left.D, c.right.K, c.right.D, c.image_size, c.R, c.T, c.R1, c.R2, c.P1, c.P2, c.Q,
                    cv::CALIB_ZERO_DISPARITY, 0.0, c.image_size, &c.roi_left, &c.roi_right);
  for (cv::Mat* m : {&c.R1, &c.R2, &c.P1, &c.P2, &c.Q}) m->convertTo(*m, CV_64F);
}

nlohmann::json to_json(const StereoCalibration& c) {
  nlohmann::json j;
  j["format"] = "robus-stereo-calibration";
  j["board"] = {{"pattern", board_pattern_name(c.board.pattern)},
                {"cols", c.board.cols},
                {"rows", c.board.rows},
                {"square_m", c.board.square_m}};
  if (c.board.pattern == BoardPattern::kCharuco) {
    j["board"]["marker_m"] = c.board.marker_m > 0.0 ? c.board.marker_m : 0.75 * c.board.square_m;
    j["board"]["dictionary"] = c.board.dictionary;
  }
  j["image_size"] = {c.image_size.width, c.image_size.height};
  auto cam = [](const CameraIntrinsics& k) {
    return nlohmann::json{{"camera_matrix", mat_json(k.K)}, {"distortion", vec_json(k.D)}, {"rms_alone_px", k.rms_alone_px}};
  };
  j["left"] = cam(c.left);
  j["right"] = cam(c.right);
  j["R"] = mat_json(c.R);
  j["T_m"] = vec_json(c.T);
  j["E"] = mat_json(c.E);
  j["F"] = mat_json(c.F);
  j["rectification"] = {{"R1", mat_json(c.R1)}, {"R2", mat_json(c.R2)}, {"P1", mat_json(c.P1)},
                        {"P2", mat_json(c.P2)}, {"Q", mat_json(c.Q)},   {"roi_left", rect_json(c.roi_left)},
                        {"roi_right", rect_json(c.roi_right)}};
  j["rms_reprojection_px"] = c.rms_reprojection_px;
  j["baseline_m"] = c.baseline_m();
  j["baseline_squares"] = c.baseline_m() / c.board.square_m;
  auto pairs = nlohmann::json::array();
  for (const auto& p : c.pairs) {
    nlohmann::json q{{"left", p.left}, {"right", p.right}, {"used", p.used}};
    if (p.used) {
      q["corners"] = p.corners;
      q["rms_left_px"] = p.rms_left_px;
      q["rms_right_px"] = p.rms_right_px;
    } else {
      q["reason"] = p.reason;
    }
    pairs.push_back(q);
  }
  j["pairs"] = pairs;
  j["pairs_used"] = c.pairs_used();
  return j;
}

void write_opencv_yaml(const std::string& path, const StereoCalibration& c, bool force) {
  const std::string ext = file_extension(path);
  if (ext != "yaml" && ext != "yml" && ext != "xml")
    throw UsageError(path + ": an OpenCV calibration file must end in .yaml, .yml or .xml");
  AtomicOutput out(path, force);
  // FileStorage picks the format by the name's extension: give the temporary file the same one.
  const std::string tmp = out.temp_path() + "." + ext;
  {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw RuntimeFailure(path + ": cannot write");
    fs << "image_width" << c.image_size.width << "image_height" << c.image_size.height;
    fs << "K1" << c.left.K << "D1" << c.left.D << "K2" << c.right.K << "D2" << c.right.D;
    fs << "R" << c.R << "T" << c.T << "E" << c.E << "F" << c.F;
    fs << "R1" << c.R1 << "R2" << c.R2 << "P1" << c.P1 << "P2" << c.P2 << "Q" << c.Q;
    fs << "rms" << c.rms_reprojection_px << "baseline" << c.baseline_m() << "square_size" << c.board.square_m;
    fs.release();
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out.temp_path(), ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw RuntimeFailure(path + ": cannot write");
  }
  out.commit();
}

StereoCalibration read_stereo_calibration(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "cannot open (no such file)");
  const std::string ext = file_extension(path);
  StereoCalibration c;
  if (ext == "yaml" || ext == "yml" || ext == "xml") {
    cv::FileStorage fs;
    try {
      fs.open(path, cv::FileStorage::READ);
    } catch (const cv::Exception&) {
      throw InputError(path, "not an OpenCV FileStorage file");
    }
    if (!fs.isOpened()) throw InputError(path, "not an OpenCV FileStorage file");
    try {
      int w = 0, h = 0;
      fs["image_width"] >> w;
      fs["image_height"] >> h;
      if (w <= 0 || h <= 0) throw InputError(path, "image_width / image_height missing or not positive");
      c.image_size = cv::Size(w, h);
      fs["K1"] >> c.left.K;
      fs["D1"] >> c.left.D;
      fs["K2"] >> c.right.K;
      fs["D2"] >> c.right.D;
      fs["R"] >> c.R;
      fs["T"] >> c.T;
      fs["rms"] >> c.rms_reprojection_px;
    } catch (const cv::Exception&) {
      throw InputError(path, "malformed OpenCV calibration");
    }
    check_shape(c.left.K, 3, 3, path, "K1");
    check_shape(c.right.K, 3, 3, path, "K2");
    check_shape(c.R, 3, 3, path, "R");
    check_shape(c.T, 3, 1, path, "T");
    if (c.left.D.empty() || c.right.D.empty()) throw InputError(path, "D1 / D2 missing");
    for (cv::Mat* m : {&c.left.K, &c.right.K, &c.R, &c.T, &c.left.D, &c.right.D}) m->convertTo(*m, CV_64F);
    c.T = c.T.reshape(1, 3);
    c.left.D = c.left.D.reshape(1, 1);
    c.right.D = c.right.D.reshape(1, 1);
    rectify(c);
    return c;
  }
  const nlohmann::json j = io::read_json_file(path);
  // A simulated rig's truth (phantom-sim stereo-pair) has the same camera keys, and no board.
  const bool rig = j.is_object() && j.value("format", "") == "robus-stereo-rig";
  io::validate_input_json(j, rig ? "stereo-rig" : "stereo-calibration", path);
  c.image_size = cv::Size(j["image_size"][0].get<int>(), j["image_size"][1].get<int>());
  if (!rig) {
    c.board.pattern = parse_board_pattern(j["board"]["pattern"].get<std::string>());
    c.board.cols = j["board"]["cols"].get<int>();
    c.board.rows = j["board"]["rows"].get<int>();
    c.board.square_m = j["board"]["square_m"].get<double>();
    c.rms_reprojection_px = j["rms_reprojection_px"].get<double>();
  }
  c.left.K = json_mat(j["left"]["camera_matrix"], 3, 3, path, "left.camera_matrix");
  c.left.D = json_vec(j["left"]["distortion"], path, "left.distortion");
  c.right.K = json_mat(j["right"]["camera_matrix"], 3, 3, path, "right.camera_matrix");
  c.right.D = json_vec(j["right"]["distortion"], path, "right.distortion");
  c.R = json_mat(j["R"], 3, 3, path, "R");
  c.T = json_vec(j["T_m"], path, "T_m").reshape(1, 3);
  // The rectification is recomputed from the calibration rather than trusted (same numbers for a
  // file this tool wrote; consistent ones for a file edited by hand).
  rectify(c);
  return c;
}

}  // namespace robus::vision
