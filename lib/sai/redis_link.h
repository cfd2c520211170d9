#pragma once
// One connection to a Redis server for a 1 kHz loop (hiredis underneath): connect with a
// timeout, AUTH when a password is configured, and pipelined round trips — append the cycle's
// commands, then read all their replies. Every failure (cannot connect, a timeout, a lost
// connection, an error reply) throws TransportError, which the scan runner turns into a safety
// stop (lib/arm/arm_interface.h).
#include <chrono>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct redisContext;
struct redisReply;

namespace robus::sai {

class TransportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// redis://[:PASSWORD@]HOST[:PORT][/PREFIX]. The password never comes from the command line
// (every user sees it in ps): parse_redis_url refuses one in the URL, and redis_password()
// reads it from a file or the environment.
struct RedisEndpoint {
  std::string host = "127.0.0.1";
  int port = 6379;
  std::string prefix = "sai";
  std::string password;  // empty: no AUTH
  std::string describe() const;  // "redis://HOST:PORT/PREFIX" (never the password)
};

// `option` names the command-line option in the UsageError ("--arm").
RedisEndpoint parse_redis_url(const std::string& url, const std::string& option);

// The password: the first line of `file` when given (InputError when unreadable), else the
// environment variable ROBUS_REDIS_PASSWORD, else REDISCLI_AUTH (redis-cli's), else "".
std::string redis_password(const std::string& file);

// A Redis reply, viewed without copying (valid until the next round trip).
struct ReplyView {
  enum class Type { kNil, kString, kInteger, kStatus, kArray, kError, kOther } type = Type::kNil;
  const char* data = nullptr;
  std::size_t size = 0;
  long long integer = 0;
  std::string text() const { return std::string(data ? data : "", size); }
};

class RedisLink {
 public:
  // Connects (timeout: connect and every read/write). `client_name` is set with CLIENT SETNAME
  // so a driver (and a person with redis-cli) can tell the controller's connection apart.
  RedisLink(const RedisEndpoint& endpoint, std::chrono::microseconds timeout, const std::string& client_name);
  ~RedisLink();
  RedisLink(const RedisLink&) = delete;
  RedisLink& operator=(const RedisLink&) = delete;

  void set_timeout(std::chrono::microseconds timeout);
  // Queue a command (arguments as they go on the wire, binary-safe). The views are copied into
  // the output buffer at once: nothing is allocated for them (the driver's 1 kHz loop uses it).
  void append(int argc, const char* const* argv, const std::size_t* lengths);
  void append(std::initializer_list<std::string_view> args);
  // Send everything queued and read one reply per command; error replies throw.
  void round_trip();
  std::size_t replies() const { return replies_.size(); }
  // The i-th reply of the last round trip; for an array reply, element j of it.
  ReplyView reply(std::size_t i) const;
  ReplyView element(std::size_t i, std::size_t j) const;
  // One command, one reply (setup and tests; not for the cycle).
  ReplyView command(std::initializer_list<std::string_view> args);
  const RedisEndpoint& endpoint() const { return endpoint_; }

 private:
  void free_replies();
  RedisEndpoint endpoint_;
  redisContext* c_ = nullptr;
  std::size_t pending_ = 0;
  std::vector<redisReply*> replies_;
};

}  // namespace robus::sai
