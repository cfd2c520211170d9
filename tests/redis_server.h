#pragma once
// A redis-server for a test: the suite's when .ci/run started one (ROBUS_TEST_REDIS_PORT; the
// test then keeps to a key prefix of its own, prefix()), else a private one on a free loopback
// port, no persistence, stopped when the object goes. available() is false when redis-server is
// not installed (the test then skips; scripts/install-deps.sh installs it).
#include <arpa/inet.h>
#include <fcntl.h>
#include <hiredis/hiredis.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

namespace robus::test {

inline int free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

class RedisServer {
 public:
  RedisServer() {
    prefix_ = "t" + std::to_string(::getpid());
    if (const char* shared = std::getenv("ROBUS_TEST_REDIS_PORT"); shared && *shared) {
      port_ = std::atoi(shared);
      shared_ = true;
      return;
    }
    for (const char* c : {"/usr/bin/redis-server", "/usr/local/bin/redis-server"})
      if (std::filesystem::exists(c)) server_ = c;
    if (server_.empty()) return;
    port_ = free_tcp_port();
    pid_ = fork();
    if (pid_ == 0) {
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      ::dup2(null, 2);
      const std::string p = std::to_string(port_);
      execl(server_.c_str(), server_.c_str(), "--port", p.c_str(), "--bind", "127.0.0.1", "--save", "", "--appendonly",
            "no", "--daemonize", "no", "--loglevel", "warning", static_cast<char*>(nullptr));
      _exit(127);
    }
    for (int i = 0; i < 200; ++i) {
      redisContext* c = redisConnect("127.0.0.1", port_);
      const bool up = c && !c->err;
      if (c) redisFree(c);
      if (up) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ~RedisServer() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  RedisServer(const RedisServer&) = delete;
  RedisServer& operator=(const RedisServer&) = delete;
  bool available() const { return pid_ > 0 || shared_; }
  int port() const { return port_; }
  // The key prefix of this test ("sai" would collide with another test on a shared server).
  const std::string& prefix() const { return prefix_; }

 private:
  std::string server_, prefix_;
  bool shared_ = false;
  int port_ = 0;
  pid_t pid_ = -1;
};

}  // namespace robus::test
