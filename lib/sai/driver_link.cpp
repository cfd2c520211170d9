#include "sai/driver_link.h"

#include <sstream>

#include "sai/redis_value.h"

namespace robus::sai {
namespace {

enum CommandKey { kTorques, kCounter, kSession, kRunning, kCommandKeys };

}  // namespace

DriverLink::DriverLink(const RedisEndpoint& endpoint, const KeyNames& names, std::chrono::microseconds timeout)
    : keys_([&] {
        KeyNames k = names;
        k.prefix = endpoint.prefix;
        return make_sai_keys(k);
      }()),
      link_(endpoint, timeout, "robus-arm-sim@" + endpoint.prefix) {
  for (std::string* s : {&q_text_, &dq_text_, &tau_text_, &force_text_, &moment_text_}) s->reserve(256);
}

void DriverLink::announce(const std::string& identity_json) {
  const double zeros[7] = {0, 0, 0, 0, 0, 0, 0};
  format_vector(zeros, 7, tau_text_);
  link_.append({"SET", keys_.driver_identity, identity_json});
  link_.append({"SET", keys_.driver_status, "waiting"});
  link_.append({"SET", keys_.control_torques, tau_text_});
  link_.append({"DEL", keys_.lockstep_go, keys_.lockstep_done, keys_.command_counter, keys_.controller_session,
                keys_.applied_command_counter});
  link_.round_trip();
}

void DriverLink::queue_publish(const DriverSensors& s) {
  format_vector(s.q, 7, q_text_);
  format_vector(s.dq, 7, dq_text_);
  format_vector(s.tau, 7, tau_text_);
  counter_text_ = std::to_string(s.state_counter);
  const char* argv[17];
  std::size_t len[17];
  int n = 0;
  const auto add = [&](const std::string& a) {
    argv[n] = a.data();
    len[n] = a.size();
    ++n;
  };
  static const std::string mset = "MSET";
  add(mset);
  add(keys_.joint_positions), add(q_text_);
  add(keys_.joint_velocities), add(dq_text_);
  add(keys_.joint_torques), add(tau_text_);
  add(keys_.state_counter), add(counter_text_);
  if (s.force && s.moment) {
    format_vector(s.force, 3, force_text_);
    format_vector(s.moment, 3, moment_text_);
    add(keys_.ft_force), add(force_text_);
    add(keys_.ft_moment), add(moment_text_);
  }
  if (s.applied_command_counter >= 0) {
    applied_text_ = std::to_string(s.applied_command_counter);
    add(keys_.applied_command_counter), add(applied_text_);
  }
  if (s.status) add(keys_.driver_status), add(*s.status);
  link_.append(n, argv, len);
}

void DriverLink::queue_command_read() {
  link_.append({"MGET", keys_.control_torques, keys_.command_counter, keys_.controller_session,
                keys_.controller_running});
}

void DriverLink::parse_command(std::size_t r, DriverCommand& c) {
  const ReplyView t = link_.element(r, kTorques);
  c.present = false;
  c.malformed = false;
  if (t.type == ReplyView::Type::kString) {
    c.text.assign(t.data, t.size);
    double tau[7];
    if (parse_vector(t.data, t.size, tau, 7) == ValueStatus::kOk) {
      c.present = true;
      for (int i = 0; i < 7; ++i) c.tau[i] = tau[i];
    } else {
      c.malformed = true;
    }
  } else {
    c.text.clear();
  }
  const ReplyView k = link_.element(r, kCounter);
  long long counter = -1;
  c.counter = k.type == ReplyView::Type::kString && parse_counter(k.data, k.size, counter) ? counter : -1;
  const ReplyView s = link_.element(r, kSession);
  if (s.type == ReplyView::Type::kString) c.session.assign(s.data, s.size);
  else c.session.clear();
  const ReplyView run = link_.element(r, kRunning);
  c.controller_running = run.type == ReplyView::Type::kString && run.size == 1 && run.data[0] == '1';
}

void DriverLink::exchange(const DriverSensors& sensors, DriverCommand& command) {
  queue_publish(sensors);
  queue_command_read();
  link_.round_trip();
  parse_command(1, command);
}

bool DriverLink::wait_step(double timeout_s, long long& counter) {
  char timeout[32];
  std::snprintf(timeout, sizeof timeout, "%.3f", timeout_s);
  link_.append({"BLPOP", keys_.lockstep_go, timeout});
  link_.round_trip();
  const ReplyView v = link_.element(0, 1);
  if (link_.reply(0).type != ReplyView::Type::kArray || v.type != ReplyView::Type::kString) return false;
  return parse_counter(v.data, v.size, counter);
}

bool DriverLink::poll_step(long long& counter) {
  const ReplyView v = link_.command({"LPOP", keys_.lockstep_go});
  return v.type == ReplyView::Type::kString && parse_counter(v.data, v.size, counter);
}

void DriverLink::read_command(DriverCommand& command) {
  queue_command_read();
  link_.round_trip();
  parse_command(0, command);
}

void DriverLink::publish_and_release(const DriverSensors& sensors, long long counter) {
  queue_publish(sensors);
  link_.append({"RPUSH", keys_.lockstep_done, std::to_string(counter)});
  link_.round_trip();
}

int DriverLink::kill_clients(const std::string& client_name) {
  const ReplyView list = link_.command({"CLIENT", "LIST"});
  std::istringstream lines(list.text());
  std::string line;
  std::vector<std::string> ids;
  while (std::getline(lines, line)) {
    if (line.find(" name=" + client_name + " ") == std::string::npos) continue;
    const std::size_t p = line.find("id=");
    if (p == std::string::npos) continue;
    ids.push_back(line.substr(p + 3, line.find(' ', p) - p - 3));
  }
  int killed = 0;
  for (const std::string& id : ids) {
    const ReplyView r = link_.command({"CLIENT", "KILL", "ID", id});
    if (r.type == ReplyView::Type::kInteger) killed += static_cast<int>(r.integer);
  }
  return killed;
}

}  // namespace robus::sai
