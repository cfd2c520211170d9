#pragma once
// Sets of images for dhash-compare: image files and frames of session files, hashed in
// parallel, compared pairwise or searched by nearest neighbour.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "image/dhash.h"

namespace robus::image {

struct ImageSource {
  std::string path;                  // image file or session file
  std::optional<std::size_t> frame;  // frame index when `path` is a session
  std::string label() const;         // "a.png" or "s.h5#12"
};

// True for session files (by extension .h5 / .hdf5).
bool is_session_path(const std::string& path);

// One source per image file; a session path expands to `frames`, or to all of its frames when
// `frames` is empty. Throws InputError for unreadable sessions or out-of-range frames.
std::vector<ImageSource> expand_sources(const std::vector<std::string>& paths,
                                        const std::vector<std::size_t>& frames = {});

// dHash of every source, in order. Files are decoded and hashed on `threads` threads; session
// frames are read with one HDF5 reader. `on_progress(done)` may be called from workers.
std::vector<Hash64> hash_sources(const std::vector<ImageSource>& sources, int threads = 0);

// Pairwise Hamming distances (row-major n x n).
std::vector<int> hamming_matrix(const std::vector<Hash64>& hashes);

// A colour picture of a distance matrix with its values and labels (the paper's Fig. "dhash").
// Rows and columns are marked by their index, or by `axis_labels` (short names such as "F1")
// when given; the legend below lists "mark: label" for the first 12.
cv::Mat render_heatmap(const std::vector<double>& matrix, std::size_t n,
                       const std::vector<std::string>& labels, const std::string& title,
                       const std::vector<std::string>& axis_labels = {});

}  // namespace robus::image
