#include "record/igtl_client.h"

#include <unistd.h>

#include <cmath>
#include <regex>
#include <thread>

#include <Eigen/Geometry>

#include "core/errors.h"
#include "record/igtl_reader.h"

namespace robus::record {
namespace {

RawPose pose_from_matrix(const igtl::Matrix4x4& m, double t_host, double t_device) {
  RawPose p;
  p.t_host = t_host;
  p.t_device = t_device;
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = m[r][c];
  const bool finite = R.allFinite() && std::isfinite(m[0][3]) && std::isfinite(m[1][3]) && std::isfinite(m[2][3]);
  // PLUS marks a missing pose with an invalid (e.g. all-zero) matrix.
  p.valid = finite && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-3 && R.determinant() > 0;
  if (p.valid) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(R).normalized();
    p.orientation = {q.w(), q.x(), q.y(), q.z()};
    p.position = {m[0][3], m[1][3], m[2][3]};
  }
  return p;
}

}  // namespace

IgtlOptions parse_igtl_url(const std::string& url, const std::string& option) {
  static const std::regex re(R"(^igtl://([^:/]+)(?::(\d{1,9}))?/?$)");
  std::smatch m;
  if (!std::regex_match(url, m, re)) throw UsageError(option + " " + url + ": expected igtl://HOST[:PORT]");
  IgtlOptions o;
  o.host = m[1];
  if (m[2].matched) o.port = std::stoi(m[2]);
  if (o.port <= 0 || o.port > 65535) throw UsageError(option + " " + url + ": port out of range");
  return o;
}

void IgtlClient::run(const RecordingContext& ctx, StreamCounters& pc, StreamCounters& ic) {
  bool ever = false, reported_down = false;
  while (!ctx.stop.load()) {
    const int fd = igtl_connect(o_.host, o_.port);
    if (fd < 0) {
      if (!reported_down) {
        ctx.event("igtl", "disconnected", "cannot connect to " + o_.host + ":" + std::to_string(o_.port) +
                                              "; retrying");
        reported_down = true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    if (ever) {
      ++pc.reconnects;
      ctx.event("igtl", "reconnected", "connected again to " + o_.host + ":" + std::to_string(o_.port));
    }
    ever = true;
    reported_down = false;
    session(fd, ctx, pc, ic);
    ::close(fd);
    if (!ctx.stop.load()) {
      ++pc.silences;
      ctx.event("igtl", "disconnected", "connection to " + o_.host + ":" + std::to_string(o_.port) + " lost");
      reported_down = true;
    }
  }
}

void IgtlClient::session(int fd, const RecordingContext& ctx, StreamCounters& pc, StreamCounters& ic) {
  IgtlStreamReader reader(fd, ctx.stop, [&ctx] { return ctx.clock.now(); });
  const IgtlStreamReader::Want want = [this](const std::string& type, const std::string& name) {
    if (type == "IMAGE") return o_.record_images && (o_.image_name.empty() || name == o_.image_name);
    return o_.record_pose;  // TRANSFORM names are checked after unpacking, TDATA names are per element
  };
  while (!ctx.stop.load()) {
    const IgtlRead r = reader.next(want);
    if (r == IgtlRead::kClosed || r == IgtlRead::kStopped) return;
    StreamCounters& c = reader.type() == "IMAGE" ? ic : pc;
    if (r == IgtlRead::kBadHeader) {
      // Nothing after a broken header can be trusted: resynchronise by reconnecting.
      ++pc.garbage;
      ctx.event("igtl", "garbage", "invalid OpenIGTLink header (version " + std::to_string(reader.version()) +
                                       ", body " + std::to_string(reader.body_bytes()) + " bytes); reconnecting");
      return;
    }
    if (r == IgtlRead::kSkipped) {
      ++c.unexpected;
      continue;
    }
    if (r == IgtlRead::kBadBody) {
      ++c.garbage;  // CRC mismatch or a body that does not parse: skip this message only
      continue;
    }
    const double t = reader.arrival_t();
    const double td_time = igtl_device_time(reader.message());
    if (igtl::TransformMessage* tm = reader.transform()) {
      if (reader.name() != o_.probe_name) {
        ++c.unexpected;
        continue;
      }
      igtl::Matrix4x4 m;
      tm->GetMatrix(m);
      ctx.journal.add(pose_from_matrix(m, t, td_time));
      ++c.samples;
    } else if (igtl::TrackingDataMessage* td = reader.tracking_data()) {
      bool found = false;
      for (int i = 0; i < td->GetNumberOfTrackingDataElements(); ++i) {
        igtl::TrackingDataElement::Pointer e;
        td->GetTrackingDataElement(i, e);
        if (std::string(e->GetName()) != o_.probe_name) continue;
        igtl::Matrix4x4 m;
        e->GetMatrix(m);
        ctx.journal.add(pose_from_matrix(m, t, td_time));
        ++c.samples;
        found = true;
      }
      if (!found) ++c.unexpected;
    } else {
      igtl::ImageMessage* im = reader.image();
      const std::uint8_t* px = igtl_grey_frame_pixels(*im);
      if (!px) {
        ++c.unexpected;  // only whole 8-bit grey 2-D B-mode frames are recorded
        continue;
      }
      int dims[3];
      im->GetDimensions(dims);
      RawImage img;
      img.t_host = t;
      img.t_device = td_time;
      img.width = dims[0];
      img.height = dims[1];
      float sp[3];
      im->GetSpacing(sp);
      img.spacing_x_m = sp[0] * 1e-3;  // OpenIGTLink image spacing is in mm
      img.spacing_y_m = sp[1] * 1e-3;
      img.pixels.assign(px, px + static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]));
      ctx.journal.add(img);
      ++c.samples;
    }
  }
}

}  // namespace robus::record
