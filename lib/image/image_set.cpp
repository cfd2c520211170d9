#include "image/image_set.h"

#include <algorithm>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/session.h"
#include "io/session_writer.h"

namespace robus::image {

std::string ImageSource::label() const {
  return frame ? path + "#" + std::to_string(*frame) : path;
}

bool is_session_path(const std::string& path) {
  const std::string ext = file_extension(path);
  return ext == "h5" || ext == "hdf5";
}

std::vector<ImageSource> expand_sources(const std::vector<std::string>& paths,
                                        const std::vector<std::size_t>& frames) {
  std::vector<ImageSource> out;
  for (const auto& p : paths) {
    if (!is_session_path(p)) {
      out.push_back({p, std::nullopt});
      continue;
    }
    io::SessionRequirements req;
    req.ultrasound = true;
    req.skip_pixels = true;
    const io::Session s = io::read_session(p, req);
    const std::size_t n = s.ultrasound->size();
    if (frames.empty()) {
      for (std::size_t i = 0; i < n; ++i) out.push_back({p, i});
    } else {
      for (std::size_t i : frames) {
        if (i >= n)
          throw InputError(p, "frame " + std::to_string(i) + " requested, the session has " +
                                  std::to_string(n) + " frames");
        out.push_back({p, i});
      }
    }
  }
  return out;
}

std::vector<Hash64> hash_sources(const std::vector<ImageSource>& sources, int threads) {
  std::vector<Hash64> hashes(sources.size(), 0);
  std::vector<std::string> files;
  std::vector<std::size_t> file_slots;
  // Session frames grouped per file so each file is opened once.
  std::vector<std::pair<std::string, std::vector<std::size_t>>> sessions;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const auto& s = sources[i];
    if (!s.frame) {
      files.push_back(s.path);
      file_slots.push_back(i);
      continue;
    }
    auto it = std::find_if(sessions.begin(), sessions.end(), [&](const auto& e) { return e.first == s.path; });
    if (it == sessions.end()) {
      sessions.push_back({s.path, {}});
      it = sessions.end() - 1;
    }
    it->second.push_back(i);
  }
  if (!files.empty()) {
    const auto h = hash_files(files, threads);
    for (std::size_t k = 0; k < h.size(); ++k) hashes[file_slots[k]] = h[k];
  }
  DHasher hasher;
  for (const auto& [path, slots] : sessions) {
    // A window of 32 frames at a time (10 MB of 640x480 frames), consecutive ones in one read:
    // memory does not grow with the session's length.
    constexpr std::size_t kBatch = 32;
    std::vector<std::size_t> indices;
    for (std::size_t slot : slots) indices.push_back(*sources[slot].frame);
    const io::SessionFrameReader geometry(path);
    const io::FrameSupplier frames = io::frames_from_session(path, std::move(indices), kBatch);
    for (std::size_t k = 0; k < slots.size(); ++k) {
      const cv::Mat img(geometry.height(), geometry.width(), CV_8UC1, const_cast<std::uint8_t*>(frames(k)));
      hashes[slots[k]] = hasher.hash(img);
    }
  }
  return hashes;
}

std::vector<int> hamming_matrix(const std::vector<Hash64>& hashes) {
  const std::size_t n = hashes.size();
  std::vector<int> m(n * n, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) m[i * n + j] = m[j * n + i] = hamming(hashes[i], hashes[j]);
  return m;
}

cv::Mat render_heatmap(const std::vector<double>& matrix, std::size_t n,
                       const std::vector<std::string>& labels, const std::string& title,
                       const std::vector<std::string>& axis_labels) {
  auto mark = [&](std::size_t i) { return i < axis_labels.size() ? axis_labels[i] : std::to_string(i); };
  const int cell = n <= 12 ? 72 : std::max(6, 864 / static_cast<int>(std::max<std::size_t>(n, 1)));
  const int margin_left = 60, margin_top = 60, legend = 140;
  const int side = cell * static_cast<int>(n);
  cv::Mat img(margin_top + side + 20 + 22 * static_cast<int>(std::min<std::size_t>(n, 12)),
              margin_left + side + legend, CV_8UC3, cv::Scalar(255, 255, 255));
  double vmax = 0.0;
  for (double v : matrix) vmax = std::max(vmax, v);
  if (vmax <= 0.0) vmax = 1.0;
  cv::Mat scalar(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) scalar.at<std::uint8_t>(0, i) = static_cast<std::uint8_t>(i);
  cv::Mat lut;
  cv::applyColorMap(scalar, lut, cv::COLORMAP_VIRIDIS);
  auto colour = [&](double v) {
    const int k = std::clamp(static_cast<int>(v / vmax * 255.0 + 0.5), 0, 255);
    const cv::Vec3b c = lut.at<cv::Vec3b>(0, k);
    return cv::Scalar(c[0], c[1], c[2]);
  };
  cv::putText(img, title, {margin_left, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double v = matrix[i * n + j];
      const cv::Rect r(margin_left + static_cast<int>(j) * cell, margin_top + static_cast<int>(i) * cell, cell, cell);
      cv::rectangle(img, r, colour(v), cv::FILLED);
      if (cell >= 40) {
        char buf[32];
        std::snprintf(buf, sizeof buf, v == static_cast<int>(v) ? "%.0f" : "%.2f", v);
        const bool dark = v / vmax < 0.6;
        cv::putText(img, buf, {r.x + 8, r.y + cell / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                    dark ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
    }
    if (cell >= 14) {
      const std::string k = mark(i);
      // Index marks keep their historical place; named marks are right-aligned / centred.
      const int kw = axis_labels.empty() ? 10 : cv::getTextSize(k, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, nullptr).width;
      cv::putText(img, k, {margin_left - 14 - kw, margin_top + static_cast<int>(i) * cell + cell / 2 + 5},
                  cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
      cv::putText(img, k, {margin_left + static_cast<int>(i) * cell + cell / 2 - kw / 2, margin_top - 8},
                  cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
    }
  }
  // Colour bar with its range.
  const int bx = margin_left + side + 30;
  for (int y = 0; y < side; ++y)
    cv::line(img, {bx, margin_top + side - 1 - y}, {bx + 20, margin_top + side - 1 - y},
             colour(vmax * y / std::max(side - 1, 1)));
  char top[32];
  std::snprintf(top, sizeof top, "%.2f", vmax);
  cv::putText(img, top, {bx + 26, margin_top + 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "0", {bx + 26, margin_top + side}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  // Legend: index -> source (first 12).
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 12); ++i) {
    std::string l = mark(i) + ": " + labels[i];
    if (l.size() > 90) l = l.substr(0, 40) + "..." + l.substr(l.size() - 45);
    cv::putText(img, l, {10, margin_top + side + 36 + 22 * static_cast<int>(i)}, cv::FONT_HERSHEY_SIMPLEX,
                0.42, {0, 0, 0}, 1, cv::LINE_AA);
  }
  return img;
}

}  // namespace robus::image
