#pragma once
// The time-series charts of the report, from the session files, decimated for display.
#include <cstddef>
#include <string>
#include <vector>

#include "io/session.h"
#include "report/svg_chart.h"

namespace robus::report {

struct Plot {
  Chart chart;
  std::size_t samples = 0;  // samples of the longest series before decimation
  std::size_t shown = 0;    // points of the longest series drawn
  std::string note;         // e.g. what the y axis clips
};

// Colours of the phantom axes x, y, z and of three more series.
extern const char* const kAxisColors[3];

// sigma1..3 of pod.h5 (format robus-pod, schemas/pod.md) over time, log y. InputError naming the
// file when it is not a robus-pod file.
Plot pod_plot(const std::string& pod_h5, std::size_t max_points);

// The projected tracking errors of an execute-scan session per phantom axis (commands channels
// position_error in mm, orientation_error in deg, force_error in N). Empty, with `why` set,
// when the session has no such channels (recorded before they existed).
std::vector<Plot> tracking_plots(const io::Session& scan, std::size_t max_points, std::string* why);

// Force profile of a scan: |F| sensed and |F_d| desired (commands desired_force) over time.
Plot scan_force_plot(const io::Session& scan, const std::string& title, std::size_t max_points);

// Force profile of an exam (a session's wrench): |F|. Single-sample spikes far above the rest
// (more than twice the 99.9th percentile) are clipped by the y axis, and the note says so.
Plot exam_force_plot(const io::Session& exam, const std::string& title, std::size_t max_points);

nlohmann::json plot_json(const Plot& plot);  // {title, samples, shown}

}  // namespace robus::report
