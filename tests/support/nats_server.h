#pragma once
// A nats-server with JetStream on loopback, for the cluster's tests: its
// store in a folder of the test's, on a port of its own; it can be frozen
// (SIGSTOP), killed and started again on the same store and port. EXTRA
// arguments make it a node of a cluster (NatsCluster).

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <asio.hpp>

extern char** environ;

namespace posewatch::testing {

class NatsServer {
 public:
  explicit NatsServer(std::filesystem::path dir, std::vector<std::string> extra = {})
      : dir_(std::move(dir)), port_(FreePort()), extra_(std::move(extra)) {}
  // A port no one listens on now.
  static unsigned short FreePort() {
    asio::io_context io;
    asio::ip::tcp::acceptor a(io, {asio::ip::make_address("127.0.0.1"), 0});
    return a.local_endpoint().port();
  }
  ~NatsServer() { Kill(SIGKILL); }
  NatsServer(const NatsServer&) = delete;
  NatsServer& operator=(const NatsServer&) = delete;

  std::string url() const { return "nats://127.0.0.1:" + std::to_string(port_); }

  // Starts it and waits until it takes connections; false if it does not.
  bool Start() {
    std::filesystem::create_directories(dir_ / "store");
    const std::string port = std::to_string(port_), store = (dir_ / "store").string(),
                      log = (dir_ / "nats.log").string();
    std::vector<const char*> argv = {"nats-server", "-js", "-a",          "127.0.0.1", "-p",
                                     port.c_str(),  "-sd", store.c_str(), "-l",        log.c_str()};
    for (const std::string& a : extra_) argv.push_back(a.c_str());
    argv.push_back(nullptr);
    // Debian puts it in /usr/sbin, which a user's PATH may not have.
    const char* program =
        std::filesystem::exists("/usr/sbin/nats-server") ? "/usr/sbin/nats-server" : "nats-server";
    if (posix_spawnp(&pid_, program, nullptr, nullptr, const_cast<char**>(argv.data()), environ)) {
      ADD_FAILURE() << "cannot run nats-server (Debian package nats-server)";
      pid_ = 0;
      return false;
    }
    for (int i = 0; i < 100; ++i) {
      asio::io_context io;
      asio::ip::tcp::socket s(io);
      std::error_code ec;
      s.connect({asio::ip::make_address("127.0.0.1"), port_}, ec);
      if (!ec) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "nats-server did not listen on " << url() << " (see " << log << ")";
    return false;
  }
  void Kill(int signal) {
    if (pid_ == 0) return;
    ::kill(pid_, SIGCONT);  // a frozen one too
    ::kill(pid_, signal);
    waitpid(pid_, nullptr, 0);
    pid_ = 0;
  }
  // Returns once it has stopped: a signal is delivered asynchronously, and
  // a publish just after could otherwise still be answered.
  void Freeze() {
    ::kill(pid_, SIGSTOP);
    int status = 0;
    ::waitpid(pid_, &status, WUNTRACED);
  }
  void Thaw() { ::kill(pid_, SIGCONT); }

 private:
  std::filesystem::path dir_;
  unsigned short port_ = 0;
  std::vector<std::string> extra_;
  pid_t pid_ = 0;
};

// Three nats-servers in one JetStream cluster on loopback (nodes n0-n2 of
// cluster "pw", each routed to the others), in DIR.
class NatsCluster {
 public:
  explicit NatsCluster(const std::filesystem::path& dir) {
    std::vector<unsigned short> routes;
    for (int i = 0; i < 3; ++i) routes.push_back(NatsServer::FreePort());
    for (int i = 0; i < 3; ++i) {
      std::string others;
      for (int j = 0; j < 3; ++j) {
        if (j == i) continue;
        others += (others.empty() ? "" : ",") + std::string("nats://127.0.0.1:") +
                  std::to_string(routes[j]);
      }
      const std::string name = "n" + std::to_string(i);
      nodes_.push_back(std::make_unique<NatsServer>(
          dir / name, std::vector<std::string>{"-n", name, "--cluster_name", "pw", "--cluster",
                                               "nats://127.0.0.1:" + std::to_string(routes[i]),
                                               "--routes", others}));
    }
  }
  bool Start() {
    for (auto& n : nodes_) {
      if (!n->Start()) return false;
    }
    return true;
  }
  NatsServer& node(int i) { return *nodes_[i]; }
  std::vector<std::string> urls() const {
    std::vector<std::string> u;
    for (const auto& n : nodes_) u.push_back(n->url());
    return u;
  }

 private:
  std::vector<std::unique_ptr<NatsServer>> nodes_;
};

}  // namespace posewatch::testing
