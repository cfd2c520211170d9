#pragma once
// F/T from the SAI Redis keys: the SAI ATI driver publishes `<prefix>::force` and
// `<prefix>::moment` (JSON arrays, plain Redis strings, already negated: the force the sensor
// applies to the environment). URL: redis://HOST[:PORT][/PREFIX], default prefix
// `sai::sensors::FrankaRobot::ft_sensor::end-effector`. Both keys are read together (one
// pipelined round trip) at `poll_hz`; a sample is recorded when the value changes.
#include <string>

#include "record/source.h"

namespace robus::record {

struct RedisFtOptions {
  std::string host = "127.0.0.1";
  int port = 6379;
  std::string prefix = "sai::sensors::FrankaRobot::ft_sensor::end-effector";
  double poll_hz = 2000.0;
};

RedisFtOptions parse_redis_url(const std::string& url);

class RedisFtClient {
 public:
  explicit RedisFtClient(const RedisFtOptions& options) : o_(options) {}
  void run(const RecordingContext& ctx, StreamCounters& counters);

 private:
  RedisFtOptions o_;
};

// "[1.5, -2, 3]" -> 3 values; false when it is not an array of three finite numbers.
bool parse_vector3(const std::string& text, double out[3]);

}  // namespace robus::record
