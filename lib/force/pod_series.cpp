#include "force/pod_series.h"

#include <cmath>
#include <functional>

#include <H5Cpp.h>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/provenance.h"
#include "io/csv.h"
#include "io/hdf5_util.h"
#include "io/session.h"

namespace robus::force {

ForceSeries load_force_series(const std::string& path) {
  const std::string ext = file_extension(path);
  ForceSeries s;
  if (ext == "h5" || ext == "hdf5") {
    io::SessionRequirements req;
    req.wrench = true;
    req.skip_pixels = true;
    io::Session session = io::read_session(path, req);
    s.t = std::move(session.wrench->t);
    s.force = std::move(session.wrench->force);
    s.frame = session.wrench->frame;
    for (std::size_t i = 0; i < s.force.size(); ++i)
      if (!s.force[i].allFinite())
        throw InputError(path, "/streams/wrench/force: sample " + std::to_string(i) + " is not finite");
  } else if (ext == "csv" || ext == "txt") {
    io::CsvTable table = io::read_csv(path, {"t", "fx", "fy", "fz"});
    const auto& t = table.columns[static_cast<std::size_t>(table.column("t"))];
    const auto& fx = table.columns[static_cast<std::size_t>(table.column("fx"))];
    const auto& fy = table.columns[static_cast<std::size_t>(table.column("fy"))];
    const auto& fz = table.columns[static_cast<std::size_t>(table.column("fz"))];
    s.t = t;
    s.force.resize(t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (i && t[i] < t[i - 1])
        throw InputError(path, "column 't' decreases at data row " + std::to_string(i + 1));
      s.force[i] = {fx[i], fy[i], fz[i]};
    }
  } else {
    throw InputError(path, "unknown input type '." + ext + "' (expected .h5 session or .csv)");
  }
  if (s.t.empty()) throw InputError(path, "no force samples");
  return s;
}

PodSeries extract_pod(const ForceSeries& series, const ContactDirectionOptions& options,
                      const std::function<void(std::size_t)>& on_progress) {
  ContactDirectionEstimator estimator(options);
  PodSeries out;
  out.window = options.window;
  const std::size_t n = series.t.size();
  out.t = series.t;
  out.n.resize(n);
  out.sigma.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& e = estimator.update(series.force[i]);
    out.n[i] = e.n;
    out.sigma[i] = e.sigma;
    if (on_progress && (i % 65536 == 0 || i + 1 == n)) on_progress(i + 1);
  }
  return out;
}

nlohmann::json summarize(const PodSeries& pod) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double r12 = 0.0, r13 = 0.0;
  std::size_t n12 = 0, n13 = 0;
  for (const auto& s : pod.sigma) {
    mean += s;
    // Ratios only where the smaller value is resolved (see ContactDirectionEstimate::sigma).
    const double floor = 1e-6 * s[0];
    if (s[1] > floor) {
      r12 += s[0] / s[1];
      ++n12;
    }
    if (s[2] > floor) {
      r13 += s[0] / s[2];
      ++n13;
    }
  }
  const double count = static_cast<double>(std::max<std::size_t>(pod.sigma.size(), 1));
  mean /= count;
  nlohmann::json j;
  j["samples"] = pod.sigma.size();
  j["window"] = pod.window;
  j["sigma_mean_N"] = {mean[0], mean[1], mean[2]};
  j["ratio12_mean"] = n12 ? r12 / static_cast<double>(n12) : 0.0;
  j["ratio13_mean"] = n13 ? r13 / static_cast<double>(n13) : 0.0;
  j["ratio_samples"] = {n12, n13};
  j["t_start_s"] = pod.t.empty() ? 0.0 : pod.t.front();
  j["t_end_s"] = pod.t.empty() ? 0.0 : pod.t.back();
  return j;
}

void write_pod_series(const std::string& path, const PodSeries& pod, const std::string& input,
                      bool force) {
  const std::string ext = path == "-" ? "csv" : file_extension(path);
  if (ext == "csv") {
    std::vector<std::vector<double>> cols(7);
    for (auto& c : cols) c.reserve(pod.t.size());
    for (std::size_t i = 0; i < pod.t.size(); ++i) {
      cols[0].push_back(pod.t[i]);
      for (int k = 0; k < 3; ++k) cols[static_cast<std::size_t>(1 + k)].push_back(pod.n[i][k]);
      for (int k = 0; k < 3; ++k) cols[static_cast<std::size_t>(4 + k)].push_back(pod.sigma[i][k]);
    }
    write_text_output(path, io::format_csv({"t", "nx", "ny", "nz", "sigma1", "sigma2", "sigma3"}, cols),
                      force);
    return;
  }
  if (ext != "h5" && ext != "hdf5")
    throw UsageError(path + ": output must end in .h5, .hdf5 or .csv");
  AtomicOutput out(path, force);
  {
    H5::H5File file(out.temp_path(), H5F_ACC_TRUNC);
    H5::Group root = file.openGroup("/");
    io::h5::set_attr(root, "format", "robus-pod");
    io::h5::set_attr(root, "format_version", "1.0");
    io::h5::set_attr(root, "provenance", provenance().to_json().dump());
    io::h5::set_attr(root, "input", input);
    io::h5::set_attr(root, "window", static_cast<double>(pod.window));
    std::vector<double> n, sigma;
    n.reserve(pod.t.size() * 3);
    sigma.reserve(pod.t.size() * 3);
    for (std::size_t i = 0; i < pod.t.size(); ++i) {
      n.insert(n.end(), {pod.n[i].x(), pod.n[i].y(), pod.n[i].z()});
      sigma.insert(sigma.end(), {pod.sigma[i].x(), pod.sigma[i].y(), pod.sigma[i].z()});
    }
    io::h5::write_f64(root, "t", pod.t, {pod.t.size()});
    io::h5::write_f64(root, "n", n, {pod.t.size(), 3});
    io::h5::write_f64(root, "sigma", sigma, {pod.t.size(), 3});
    H5::DataSet t = root.openDataSet("t");
    io::h5::set_attr(t, "units", "s");
    H5::DataSet nd = root.openDataSet("n");
    io::h5::set_attr(nd, "units", "1");
    H5::DataSet sd = root.openDataSet("sigma");
    io::h5::set_attr(sd, "units", "N");
    file.close();
  }
  out.commit();
}

}  // namespace robus::force
