#pragma once
// A live OpenIGTLink server for watching a scan as it runs (`execute-scan --serve-igtl PORT`),
// e.g. in 3D Slicer's OpenIGTLinkIF module (docs/slicer.md), which connects as a client. Any
// number of clients; each gets
// - TRANSFORM `ProbeToReference`: the probe face frame in the Reference frame, translation in
//   mm (as PLUS and Slicer expect), at most options.pose_rate_hz in controller time;
// - IMAGE `Image_Reference`: every B-mode frame, 8-bit grey, its spacing in mm and its own
//   matrix placing it in the Reference frame (OpenIGTLink's image origin is the image centre:
//   igtl_image_matrix), so that Slicer shows the slice where it was taken.
// Reference is whatever frame the caller gives the poses in; execute-scan gives the robot base
// frame. Timestamps are the controller time plus options.timestamp_offset_s.
//
// The control thread hands poses and frames over through bounded single-producer queues of
// preallocated slots (core/spsc_ring.h): publish_pose/publish_frame never block and never
// allocate; when a queue is full the item is dropped and counted. A sender thread packs the
// messages (libopenigtlink), accepts clients, sends, and drops a client that stops taking data
// for options.send_timeout_s. Whatever clients send is read and ignored.
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "arm/image_source.h"
#include "core/spsc_ring.h"
#include "record/igtl_client.h"

namespace robus::record {

struct IgtlLiveOptions {
  std::string host = "127.0.0.1";             // address to listen on
  int port = kIgtlPort;                       // 0 = any free port (see port())
  std::string transform_name = "ProbeToReference";
  std::string image_name = "Image_Reference";
  double pose_rate_hz = 50.0;                 // TRANSFORMs at most this often (controller time; 0 = every pose)
  int frame_width = 640, frame_height = 480;  // largest frame the queue holds (the image stream's size)
  std::size_t frame_slots = 4;                // frames waiting to be sent
  std::size_t pose_slots = 64;                // poses waiting to be sent
  double timestamp_offset_s = 0.0;            // message timestamp = controller time + this
  double send_timeout_s = 1.0;                // a client taking no data this long is dropped
};

struct IgtlLiveCounters {
  std::atomic<std::uint64_t> transforms_queued{0}, images_queued{0};
  std::atomic<std::uint64_t> transforms_dropped{0}, images_dropped{0};  // queue full (or frame too large)
  std::atomic<std::uint64_t> transforms_sent{0}, images_sent{0};        // messages written, summed over clients
  std::atomic<std::uint64_t> clients_accepted{0}, clients_dropped{0};   // dropped: too slow or gone
  nlohmann::json to_json() const;
};

// The OpenIGTLink IMAGE matrix of a width x height frame whose pixel (col, row) sits at
// image_to_reference * (col * spacing_x, row * spacing_y, 0, 1) (m): columns 0-2 the unit
// directions of i (columns), j (rows) and k (normal) in the Reference frame, column 3 the
// centre of the image in mm, (size - 1) / 2 pixels from the first pixel along i and j.
Eigen::Matrix4d igtl_image_matrix(const Eigen::Matrix4d& image_to_reference, int width, int height,
                                  double spacing_x_m, double spacing_y_m);

class IgtlLiveServer {
 public:
  // Listens on host:port and starts the sender thread; UsageError when it cannot listen there.
  explicit IgtlLiveServer(const IgtlLiveOptions& options);
  ~IgtlLiveServer();
  IgtlLiveServer(const IgtlLiveServer&) = delete;
  IgtlLiveServer& operator=(const IgtlLiveServer&) = delete;

  int port() const { return port_; }
  const std::string& host() const { return o_.host; }
  int clients() const { return clients_.load(); }
  const IgtlLiveCounters& counters() const { return counters_; }

  // From one producer thread (the control cycle): never block, never allocate.
  // The probe pose at controller time t (m); sent if pose_rate_hz allows.
  void publish_pose(double t, const Eigen::Isometry3d& probe_in_reference);
  // A B-mode frame (copied) and the probe pose it was taken at (m).
  void publish_frame(const arm::UltrasoundFrame& frame, const Eigen::Isometry3d& probe_in_reference);

  // Sends what is queued, closes the clients and ends the sender thread (also the destructor).
  void stop();

 private:
  struct PoseSlot {
    double t = 0.0;
    Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  };
  struct FrameSlot {
    double t = 0.0;
    int width = 0, height = 0;
    double spacing_x_m = 0.0, spacing_y_m = 0.0;
    Eigen::Matrix4d image_to_reference = Eigen::Matrix4d::Identity();
    std::vector<std::uint8_t> pixels;  // frame_width * frame_height, allocated once
  };
  void run();
  void service_sockets(std::vector<int>& clients, int timeout_ms);
  void send_queued(std::vector<int>& clients);
  // Writes one packed message to every client; drops those that fail. Returns the deliveries.
  std::uint64_t broadcast(std::vector<int>& clients, const void* data, std::size_t bytes);

  IgtlLiveOptions o_;
  IgtlLiveCounters counters_;
  SpscRing<PoseSlot> poses_;
  SpscRing<FrameSlot> frames_;
  double last_pose_t_ = -1e300;  // producer side: the rate limit
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<int> clients_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace robus::record
