#include "record/redis_ft.h"

#include <hiredis/hiredis.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <regex>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/errors.h"

namespace robus::record {

RedisFtOptions parse_redis_url(const std::string& url) {
  static const std::regex re(R"(^redis://([^:/]+)(?::(\d+))?(?:/(.*))?$)");
  std::smatch m;
  if (!std::regex_match(url, m, re)) throw UsageError("--ft " + url + ": expected redis://HOST[:PORT][/KEY_PREFIX]");
  RedisFtOptions o;
  o.host = m[1];
  if (m[2].matched) o.port = std::stoi(m[2]);
  if (m[3].matched && !m[3].str().empty()) o.prefix = m[3];
  if (o.port <= 0 || o.port > 65535) throw UsageError("--ft " + url + ": port out of range");
  return o;
}

bool parse_vector3(const std::string& text, double out[3]) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_array() || j.size() != 3) return false;
  for (int i = 0; i < 3; ++i) {
    if (!j[static_cast<std::size_t>(i)].is_number()) return false;
    out[i] = j[static_cast<std::size_t>(i)].get<double>();
    if (!std::isfinite(out[i])) return false;
  }
  return true;
}

void RedisFtClient::run(const RecordingContext& ctx, StreamCounters& c) {
  const std::string src = "ft";
  const std::string force_key = o_.prefix + "::force", moment_key = o_.prefix + "::moment";
  redisContext* rc = nullptr;
  bool reported_down = false, ever = false;
  std::string last_f, last_m;
  double last_change = ctx.clock.now();
  bool silent = false;
  const auto period = std::chrono::duration<double>(1.0 / o_.poll_hz);
  auto next = std::chrono::steady_clock::now();
  while (!ctx.stop.load()) {
    if (!rc) {
      timeval tv{0, 200000};
      rc = redisConnectWithTimeout(o_.host.c_str(), o_.port, tv);
      if (!rc || rc->err) {
        if (!reported_down) {
          ctx.event(src, "disconnected", "cannot connect to redis " + o_.host + ":" + std::to_string(o_.port) +
                                             (rc ? std::string(" (") + rc->errstr + ")" : std::string()));
          reported_down = true;
        }
        if (rc) redisFree(rc);
        rc = nullptr;
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        continue;
      }
      redisSetTimeout(rc, tv);
      if (ever) {
        ++c.reconnects;
        ctx.event(src, "reconnected", "redis connection restored");
      }
      ever = true;
      reported_down = false;
    }
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    std::this_thread::sleep_until(next);
    redisAppendCommand(rc, "GET %s", force_key.c_str());
    redisAppendCommand(rc, "GET %s", moment_key.c_str());
    redisReply* r[2] = {nullptr, nullptr};
    bool io_ok = true;
    for (auto& reply : r) {
      void* p = nullptr;
      if (redisGetReply(rc, &p) != REDIS_OK) io_ok = false;
      reply = static_cast<redisReply*>(p);
    }
    const double t = ctx.clock.now();
    if (!io_ok) {
      for (auto* reply : r)
        if (reply) freeReplyObject(reply);
      ++c.silences;
      ctx.event(src, "disconnected", "redis connection lost");
      redisFree(rc);
      rc = nullptr;
      reported_down = true;
      next = std::chrono::steady_clock::now();
      continue;
    }
    const bool both = r[0]->type == REDIS_REPLY_STRING && r[1]->type == REDIS_REPLY_STRING;
    std::string fs = both ? std::string(r[0]->str, r[0]->len) : "";
    std::string ms = both ? std::string(r[1]->str, r[1]->len) : "";
    const bool wrong_type = !both && (r[0]->type != REDIS_REPLY_NIL || r[1]->type != REDIS_REPLY_NIL);
    freeReplyObject(r[0]);
    freeReplyObject(r[1]);
    if (wrong_type) ++c.unexpected;
    if (!both || (fs == last_f && ms == last_m)) {
      if (t - last_change > kSilenceTimeoutS && !silent) {
        silent = true;
        ++c.silences;
        ctx.event(src, "silence", "the F/T keys " + force_key + " / ::moment have not changed for " +
                                      std::to_string(kSilenceTimeoutS) + " s");
      }
      continue;
    }
    last_f = fs;
    last_m = ms;
    last_change = t;
    if (silent) {
      silent = false;
      ctx.event(src, "resumed", "the F/T keys change again");
    }
    RawWrench w;
    w.t_host = t;
    w.t_device = std::numeric_limits<double>::quiet_NaN();
    w.sequence = static_cast<std::uint32_t>(c.samples.load() + 1);
    if (!parse_vector3(fs, w.ft.data()) || !parse_vector3(ms, w.ft.data() + 3)) {
      ++c.garbage;
      continue;
    }
    ctx.journal.add(w);
    ++c.samples;
    c.last_value = std::sqrt(w.ft[0] * w.ft[0] + w.ft[1] * w.ft[1] + w.ft[2] * w.ft[2]);
  }
  if (rc) redisFree(rc);
}

}  // namespace robus::record
