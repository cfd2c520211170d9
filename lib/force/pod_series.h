#pragma once
// pod-extract's pipeline: a recorded force series in, the contact direction n and the
// normalised singular values per sample out (see contact_direction.h for the estimator).
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "force/contact_direction.h"

namespace robus::force {

struct ForceSeries {
  std::vector<double> t;               // s
  std::vector<Eigen::Vector3d> force;  // N
  std::string frame;                   // frame of the forces, when the source says
};

// A robus session file (.h5/.hdf5: the wrench stream) or a CSV with header t,fx,fy,fz.
// Throws InputError naming the file on anything unusable.
ForceSeries load_force_series(const std::string& path);

struct PodSeries {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> n;
  std::vector<Eigen::Vector3d> sigma;
  int window = 0;
};

// Runs the streaming estimator over the series; `on_progress(done)` is called now and then.
PodSeries extract_pod(const ForceSeries& series, const ContactDirectionOptions& options,
                      const std::function<void(std::size_t)>& on_progress = {});

// Summary: samples, window, sigma_mean_N, ratio12_mean, ratio13_mean (means of sigma1/sigma2
// and sigma1/sigma3 over the samples whose denominator is resolved, > 1e-6 sigma1, counted in
// ratio_samples: this leaves out the first samples, whose snapshot has fewer than 3 columns),
// time span. Matches
// schemas/pod-summary.schema.json once provenance and input are added.
nlohmann::json summarize(const PodSeries& pod);

// Write per-sample results: HDF5 (.h5/.hdf5, layout in schemas/pod.md) or CSV (.csv, header
// t,nx,ny,nz,sigma1,sigma2,sigma3; "-" writes CSV to stdout). Atomic.
void write_pod_series(const std::string& path, const PodSeries& pod, const std::string& input,
                      bool force);

}  // namespace robus::force
