#include "report/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/errors.h"
#include "io/hdf5_util.h"
#include "report/decimation.h"

namespace robus::report {

const char* const kAxisColors[3] = {"#d62728", "#2ca02c", "#1f77b4"};

namespace {

void add_series(Plot& p, const std::string& label, const std::string& color, const std::vector<double>& t,
                const std::vector<double>& v, std::size_t max_points) {
  DecimatedSeries d = decimate_min_max(t, v, max_points);
  p.samples = std::max(p.samples, t.size());
  p.shown = std::max(p.shown, d.t.size());
  p.chart.series.push_back({label, color, std::move(d.t), std::move(d.v)});
}

std::vector<double> column(const Eigen::MatrixXd& m, int c, double scale) {
  std::vector<double> v(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) v[static_cast<std::size_t>(i)] = scale * m(i, c);
  return v;
}

std::vector<double> row_norms(const Eigen::MatrixXd& m) {
  std::vector<double> v(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) v[static_cast<std::size_t>(i)] = m.row(i).norm();
  return v;
}

}  // namespace

Plot pod_plot(const std::string& path, std::size_t max_points) {
  const H5::H5File file = io::h5::open_read(path);
  if (!io::h5::has_attr(file, "format") || io::h5::get_attr_string(file, "format", path, "/") != "robus-pod")
    throw InputError(path, "is not a pod-extract file (root attribute format is not robus-pod)");
  std::vector<hsize_t> shape_t, shape_s;
  const std::vector<double> t = io::h5::read_f64(file, "t", path, {}, &shape_t);
  const std::vector<double> s = io::h5::read_f64(file, "sigma", path, {3}, &shape_s);
  if (shape_s[0] != t.size()) throw InputError(path, "/sigma: rows do not match /t");
  Plot p;
  p.chart.title = "Singular values of the contact-force snapshot matrix";
  p.chart.y_label = "sigma (N, log)";
  p.chart.log_y = true;
  const char* labels[3] = {"sigma1", "sigma2", "sigma3"};
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) v[i] = s[3 * i + static_cast<std::size_t>(k)];
    add_series(p, labels[k], kAxisColors[k], t, v, max_points);
  }
  return p;
}

std::vector<Plot> tracking_plots(const io::Session& scan, std::size_t max_points, std::string* why) {
  std::vector<Plot> plots;
  if (!scan.commands) {
    if (why) *why = "the session has no commands stream";
    return plots;
  }
  struct Spec {
    const char* channel;
    const char* title;
    const char* unit;
    double scale;
  };
  const Spec specs[3] = {{"position_error", "Motion-space position error", "mm", 1000.0},
                         {"orientation_error", "Motion-space orientation error", "deg", 1.0},
                         {"force_error", "Force-space force error", "N", 1.0}};
  const auto& ch = scan.commands->channels;
  for (const Spec& s : specs) {
    const auto it = ch.find(s.channel);
    if (it == ch.end() || it->second.cols() != 3) {
      if (why)
        *why = std::string("the session has no commands/") + s.channel +
               " channel (recorded by an execute-scan older than the projected-error channels; re-run the scan)";
      return {};
    }
  }
  for (const Spec& s : specs) {
    Plot p;
    p.chart.title = s.title;
    p.chart.y_label = std::string(s.unit);
    p.chart.zero_line = true;
    p.chart.height = 200;
    const Eigen::MatrixXd& m = ch.at(s.channel);
    const char* axes[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) add_series(p, axes[k], kAxisColors[k], scan.commands->t, column(m, k, s.scale), max_points);
    plots.push_back(std::move(p));
  }
  return plots;
}

Plot scan_force_plot(const io::Session& scan, const std::string& title, std::size_t max_points) {
  Plot p;
  p.chart.title = title;
  p.chart.y_label = "N";
  p.chart.height = 200;
  if (scan.wrench) {
    std::vector<double> f(scan.wrench->size());
    for (std::size_t i = 0; i < f.size(); ++i) f[i] = scan.wrench->force[i].norm();
    add_series(p, "|F| sensed", "#1f77b4", scan.wrench->t, f, max_points);
  }
  if (scan.commands) {
    const auto it = scan.commands->channels.find("desired_force");
    if (it != scan.commands->channels.end() && it->second.cols() == 3)
      add_series(p, "|F_d| desired", "#ff7f0e", scan.commands->t, row_norms(it->second), max_points);
  }
  return p;
}

Plot exam_force_plot(const io::Session& exam, const std::string& title, std::size_t max_points) {
  Plot p;
  p.chart.title = title;
  p.chart.y_label = "N";
  p.chart.height = 200;
  if (!exam.wrench) return p;
  const auto& w = *exam.wrench;
  std::vector<double> f(w.size());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = w.force[i].norm();
  add_series(p, "|F| expert", "#9467bd", w.t, f, max_points);
  if (f.size() > 1000) {
    std::vector<double> sorted = f;
    const std::size_t k = static_cast<std::size_t>(0.999 * static_cast<double>(sorted.size()));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
    const double p999 = sorted[k], peak = *std::max_element(f.begin(), f.end());
    if (p999 > 0 && peak > 2.0 * p999) {
      p.chart.y_max = 1.5 * p999;
      const auto above = std::count_if(f.begin(), f.end(), [&](double x) { return x > p.chart.y_max; });
      char buf[160];
      std::snprintf(buf, sizeof buf, "y axis clipped at %.1f N: %ld samples above it, the largest %.0f N.",
                    p.chart.y_max, static_cast<long>(above), peak);
      p.note = buf;
    }
  }
  return p;
}

nlohmann::json plot_json(const Plot& p) {
  return {{"title", p.chart.title}, {"samples", p.samples}, {"shown", p.shown}};
}

}  // namespace robus::report
