#include "sai/redis_link.h"

#include <hiredis/hiredis.h>

#include <cstdlib>
#include <fstream>
#include <regex>

#include "core/errors.h"

namespace robus::sai {
namespace {

timeval to_timeval(std::chrono::microseconds us) {
  timeval tv;
  tv.tv_sec = static_cast<long>(us.count() / 1000000);
  tv.tv_usec = static_cast<long>(us.count() % 1000000);
  return tv;
}

ReplyView view_of(const redisReply* r) {
  ReplyView v;
  if (!r) return v;
  switch (r->type) {
    case REDIS_REPLY_NIL: v.type = ReplyView::Type::kNil; break;
    case REDIS_REPLY_STRING: v.type = ReplyView::Type::kString; break;
    case REDIS_REPLY_STATUS: v.type = ReplyView::Type::kStatus; break;
    case REDIS_REPLY_ERROR: v.type = ReplyView::Type::kError; break;
    case REDIS_REPLY_INTEGER: v.type = ReplyView::Type::kInteger; break;
    case REDIS_REPLY_ARRAY: v.type = ReplyView::Type::kArray; break;
    default: v.type = ReplyView::Type::kOther; break;
  }
  if (r->type == REDIS_REPLY_STRING || r->type == REDIS_REPLY_STATUS || r->type == REDIS_REPLY_ERROR) {
    v.data = r->str;
    v.size = r->len;
  }
  if (r->type == REDIS_REPLY_INTEGER) v.integer = r->integer;
  if (r->type == REDIS_REPLY_ARRAY) v.size = r->elements;
  return v;
}

}  // namespace

std::string RedisEndpoint::describe() const {
  return "redis://" + host + ":" + std::to_string(port) + (prefix.empty() ? "" : "/" + prefix);
}

RedisEndpoint parse_redis_url(const std::string& url, const std::string& option) {
  static const std::regex re(R"(^redis://(?:(:[^@]*)@)?([^:/@]+)(?::(\d{1,5}))?(?:/(.*))?$)");
  std::smatch m;
  if (!std::regex_match(url, m, re))
    throw UsageError(option + " " + url + ": expected redis://HOST[:PORT][/PREFIX]");
  if (m[1].matched)
    throw UsageError(option + ": a password on the command line is visible to every user of this machine; "
                              "put it in a file (--redis-password-file) or in ROBUS_REDIS_PASSWORD");
  RedisEndpoint e;
  e.host = m[2];
  if (m[3].matched) e.port = std::stoi(m[3]);
  if (m[4].matched) e.prefix = m[4];
  if (e.port <= 0 || e.port > 65535) throw UsageError(option + " " + url + ": port out of range");
  if (e.prefix.find_first_of(" \t\r\n") != std::string::npos)
    throw UsageError(option + " " + url + ": the key prefix may not contain white space");
  return e;
}

std::string redis_password(const std::string& file) {
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in) throw InputError(file, "cannot read the Redis password file");
    std::string line;
    std::getline(in, line);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty()) throw InputError(file, "the Redis password file is empty");
    return line;
  }
  for (const char* var : {"ROBUS_REDIS_PASSWORD", "REDISCLI_AUTH"})
    if (const char* v = std::getenv(var); v && *v) return v;
  return "";
}

RedisLink::RedisLink(const RedisEndpoint& endpoint, std::chrono::microseconds timeout,
                     const std::string& client_name)
    : endpoint_(endpoint) {
  const timeval tv = to_timeval(timeout);
  c_ = redisConnectWithTimeout(endpoint.host.c_str(), endpoint.port, tv);
  if (!c_ || c_->err) {
    const std::string why = c_ ? c_->errstr : "out of memory";
    if (c_) redisFree(c_);
    c_ = nullptr;
    throw TransportError("cannot connect to " + endpoint.describe() + ": " + why);
  }
  redisSetTimeout(c_, tv);
  replies_.reserve(16);
  if (!endpoint.password.empty()) {
    const ReplyView r = command({"AUTH", endpoint.password});
    (void)r;
  }
  if (!client_name.empty()) command({"CLIENT", "SETNAME", client_name});
}

RedisLink::~RedisLink() {
  free_replies();
  if (c_) redisFree(c_);
}

void RedisLink::set_timeout(std::chrono::microseconds timeout) {
  const timeval tv = to_timeval(timeout);
  if (redisSetTimeout(c_, tv) != REDIS_OK) throw TransportError("cannot set the Redis socket timeout");
}

void RedisLink::append(int argc, const char* const* argv, const std::size_t* lengths) {
  if (redisAppendCommandArgv(c_, argc, const_cast<const char**>(argv), lengths) != REDIS_OK)
    throw TransportError(endpoint_.describe() + ": cannot queue a command (" + c_->errstr + ")");
  ++pending_;
}

void RedisLink::append(std::initializer_list<std::string_view> args) {
  const char* argv[16];
  std::size_t len[16];
  int n = 0;
  for (const std::string_view a : args) {
    if (n == 16) throw std::invalid_argument("RedisLink::append: more than 16 arguments");
    argv[n] = a.data();
    len[n] = a.size();
    ++n;
  }
  append(n, argv, len);
}

void RedisLink::free_replies() {
  for (redisReply* r : replies_) freeReplyObject(r);
  replies_.clear();
}

void RedisLink::round_trip() {
  free_replies();
  const std::size_t n = pending_;
  pending_ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    void* p = nullptr;
    if (redisGetReply(c_, &p) != REDIS_OK || !p) {
      const std::string why = c_->err ? c_->errstr : "no reply";
      throw TransportError(endpoint_.describe() + ": connection lost (" + why + ")");
    }
    replies_.push_back(static_cast<redisReply*>(p));
  }
  for (const redisReply* r : replies_)
    if (r->type == REDIS_REPLY_ERROR)
      throw TransportError(endpoint_.describe() + ": the server answered " + std::string(r->str, r->len));
}

ReplyView RedisLink::reply(std::size_t i) const { return i < replies_.size() ? view_of(replies_[i]) : ReplyView{}; }

ReplyView RedisLink::element(std::size_t i, std::size_t j) const {
  if (i >= replies_.size()) return {};
  const redisReply* r = replies_[i];
  if (r->type != REDIS_REPLY_ARRAY || j >= r->elements) return {};
  return view_of(r->element[j]);
}

ReplyView RedisLink::command(std::initializer_list<std::string_view> args) {
  append(args);
  round_trip();
  return reply(0);
}

}  // namespace robus::sai
