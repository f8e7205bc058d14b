// posewatch-bench-capacity: how many patients one server core holds. The
// server runs as its own process (posewatch-server, pinned to one core), the
// load in this one (pinned to another): N simulated capture nodes streaming
// in real time, and optionally V viewers per patient. N rises level by level
// until a level is not held:
//   - every sample acknowledged,
//   - the reconstruction never more than 0.2 s behind the stream,
//   - p99 of the server's pose latency (batch arrival to pose out) < 10 ms.
// With --tls every link is TLS; with --compare-tls each level runs four
// times, plaintext, TLS, TLS, plaintext (so that neither has the first or
// the last run to itself), and the ratio of their mean p99s is reported.
// Per level it reports those, the server's CPU, its memory per patient, and
// where the core's time went by stage (the sessions' own counters, read
// from the server's --stats file).
// With --relay the servers are a cluster (docs/cluster.md): a nats-server
// (on the load's core) and a second posewatch-server, B (on the server's
// core, so that both paths' fan-out to viewers shares one core; or
// --relay-cpu), both servers with --nats, and every other viewer watches
// on B, which gets the poses through NATS. The viewers' latency is then
// reported direct and relayed, and their ratio.
//
//   posewatch-bench-capacity [--patients 10,20,...] [--viewers-per-patient V]
//                            [--server-cpu 0] [--load-cpu 1] [--take T.bvh] [--json OUT]
//                            [--tls | --compare-tls] [--relay]

#include <fcntl.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/percentile.h"
#include "capture_node/sources/simulated_source.h"
#include "capture_node/uplink/capture_loop.h"
#include "common/util/file_io.h"
#include "proto/tls_config.h"
#include "server/net/credentials.h"
#include "viewer/link/viewer_link.h"

namespace pw = posewatch;
namespace fs = std::filesystem;

namespace {

constexpr double kMaxLagSeconds = 0.2;
constexpr double kMaxP99Ms = 10;

bool PinTo(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return sched_setaffinity(0, sizeof(set), &set) == 0;
}

// Resident memory of PID in bytes (0 if it is gone).
double ResidentBytes(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/statm");
  long pages = 0, resident = 0;
  if (!(in >> pages >> resident)) return 0;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE));
}

// CPU seconds PID has used (user and system), from /proc.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Fields after the command name (which may hold spaces): state is the 3rd, utime the 14th.
  std::istringstream rest(text.substr(std::min(text.size(), text.rfind(')') + 2)));
  std::string field;
  double ticks = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i >= 14) ticks += std::strtod(field.c_str(), nullptr);
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

struct Server {
  pid_t pid = -1;
  std::string port;
};

// The certificates of a TLS run: the server's files, and the context every
// client verifies it with.
struct Tls {
  std::string cert, key;
  std::shared_ptr<asio::ssl::context> client;
};

pw::Result<Tls> MakeTls(const fs::path& dir) {
  const std::string command =
      std::string(POSEWATCH_SOURCE_DIR) + "/scripts/make-certs.sh " + dir.string() + " > /dev/null";
  if (std::system(command.c_str()) != 0) return pw::Error{"scripts/make-certs.sh failed"};
  pw::Result<std::shared_ptr<asio::ssl::context>> client =
      pw::ClientTlsContext({(dir / "ca.pem").string(), "", false}, {"127.0.0.1", "0"});
  if (!client) return client.error();
  return Tls{(dir / "server.pem").string(), (dir / "server.key").string(), *client};
}

// Runs ARGS pinned to CPU, its output in LOG, without this process's
// POSEWATCH_DEFAULT_CONFIG (a server reads no /etc/posewatch/server.toml).
pw::Result<pid_t> Spawn(std::vector<std::string> args, int cpu, const fs::path& log) {
  // Made before the fork: the child only calls what is safe after it.
  std::vector<std::string> env_text = {"POSEWATCH_DEFAULT_CONFIG="};
  for (char** e = environ; *e; ++e) {
    if (std::string_view(*e).rfind("POSEWATCH_DEFAULT_CONFIG=", 0) != 0) env_text.push_back(*e);
  }
  std::vector<char*> env;
  for (std::string& e : env_text) env.push_back(e.data());
  env.push_back(nullptr);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log_path = log.string();
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  std::fflush(nullptr);  // the child must not print this process's buffered output again
  const pid_t pid = fork();
  if (pid < 0) return pw::Error{std::string("fork: ") + std::strerror(errno)};
  if (pid == 0) {
    const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0 || dup2(fd, STDOUT_FILENO) < 0 || dup2(fd, STDERR_FILENO) < 0) _exit(125);
    if (sched_setaffinity(0, sizeof(set), &set) != 0) _exit(126);
    execve(argv[0], argv.data(), env.data());
    _exit(127);
  }
  return pid;
}

// posewatch-server on CPU, on loopback (plaintext without TLS), with the
// credentials in WORK/credentials (or CREDENTIALS) and EXTRA arguments; its
// log in WORK/server.log.
pw::Result<Server> StartServer(const std::string& binary, int cpu, const fs::path& work,
                               const std::string& db, const std::string& cache, const Tls* tls,
                               const std::vector<std::string>& extra = {},
                               fs::path credentials = {}) {
  const fs::path port_file = work / "port";
  if (credentials.empty()) credentials = work / "credentials";
  std::vector<std::string> args = {binary,
                                   "--listen",
                                   "127.0.0.1:0",
                                   "--port-file",
                                   port_file.string(),
                                   "--db",
                                   db,
                                   "--cache",
                                   cache,
                                   "--data",
                                   (work / "data").string(),
                                   "--credentials",
                                   credentials.string(),
                                   "--stats",
                                   (work / "stats.json").string()};
  if (tls) {
    args.insert(args.end(), {"--tls-cert", tls->cert, "--tls-key", tls->key});
  } else {
    args.push_back("--insecure-loopback");
  }
  args.insert(args.end(), extra.begin(), extra.end());
  fs::create_directories(work);
  pw::Result<pid_t> spawned = Spawn(std::move(args), cpu, work / "server.log");
  if (!spawned) return spawned.error();
  const pid_t pid = *spawned;
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    pw::Result<std::string> port = pw::ReadFile(port_file);
    if (port && !port->empty() && port->back() == '\n') {
      return Server{pid, port->substr(0, port->size() - 1)};
    }
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return pw::Error{"posewatch-server exited (status " + std::to_string(status) + "); see " +
                       (work / "server.log").string()};
    }
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return pw::Error{"posewatch-server did not start within 60 s"};
}

// A nats-server with JetStream on loopback (--relay), pinned to CPU, its store in WORK.
struct Nats {
  pid_t pid = -1;
  std::string url;
};

pw::Result<Nats> StartNats(int cpu, const fs::path& work) {
  fs::create_directories(work);
  // Debian puts it in /usr/sbin.
  const std::string program =
      fs::exists("/usr/sbin/nats-server") ? "/usr/sbin/nats-server" : "/usr/bin/nats-server";
  pw::Result<pid_t> pid = Spawn({program, "-js", "-a", "127.0.0.1", "-p", "-1", "-sd",
                                 (work / "store").string(), "--ports_file_dir", work.string()},
                                cpu, work / "nats.log");
  if (!pid) return pid.error();
  for (int i = 0; i < 100; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(work, ec)) {
      if (e.path().extension() != ".ports") continue;
      pw::Result<std::string> text = pw::ReadFile(e.path());
      const nlohmann::json ports =
          text ? nlohmann::json::parse(*text, nullptr, false) : nlohmann::json();
      if (ports.is_object() && ports.contains("nats") && ports["nats"].is_array() &&
          !ports["nats"].empty() && ports["nats"][0].is_string()) {
        return Nats{*pid, ports["nats"][0].get<std::string>()};
      }
    }
  }
  kill(*pid, SIGKILL);
  waitpid(*pid, nullptr, 0);
  return pw::Error{program + " did not start within 10 s; see " + (work / "nats.log").string()};
}

// The database cache is made before the first level, so that every level's
// server loads it alike: one that builds it starts with the builder's freed
// memory in its heap, one that loads it grows its heap while measured.
pw::Status MakeCache(const std::string& binary, int cpu, const fs::path& work,
                     const std::string& db, const std::string& cache) {
  std::error_code ec;
  fs::remove_all(work, ec);
  fs::create_directories(work);
  pw::Credentials credentials;
  if (pw::Result<std::string> t = credentials.Add("warm-up", pw::CredentialRole::kCapture, {"p0"});
      !t) {
    return t.error();
  }
  if (pw::Status s = credentials.Save(work / "credentials"); !s) return s;
  pw::Result<Server> server = StartServer(binary, cpu, work, db, cache, nullptr);
  if (!server) return server.error();
  kill(server->pid, SIGTERM);
  waitpid(server->pid, nullptr, 0);
  fs::remove_all(work, ec);
  return {};
}

struct Level {
  int patients = 0, viewers = 0;
  bool tls = false;
  bool held = false;
  std::string why;  // what was not held
  double take_s = 0, wall_s = 0;
  uint64_t sent = 0, stored = 0, batches = 0;
  int unfinished = 0;  // nodes whose samples were not all acknowledged
  double worst_lag_s = 0, p99_ms = 0, p50_ms = 0, viewer_p50_ms = 0, viewer_p99_ms = 0;
  // --relay: the viewers on the second server, through NATS (the others are direct).
  bool relay = false;
  double relayed_p50_ms = 0, relayed_p99_ms = 0;
  uint64_t relayed_poses_received = 0;
  double relay_server_cpu = 0;          // B's cores busy
  double server_cpu = 0, load_cpu = 0;  // cores busy
  double memory_per_patient_mb = 0;
  uint64_t poses = 0, poses_received = 0, dropped = 0;
  std::map<std::string, double> stage_share;  // cores busy, by stage
};

pw::Result<Level> RunLevel(const std::string& server_bin, int server_cpu, int relay_cpu,
                           int patients, int viewers_per, double ramp, const fs::path& work,
                           const std::string& db, const std::string& cache, const std::string& take,
                           const Tls* tls, const std::string& nats_url) {
  std::error_code ec;
  fs::remove_all(work, ec);
  fs::create_directories(work);
  pw::Credentials credentials;
  std::vector<std::string> node_tokens, viewer_tokens;
  for (int p = 0; p < patients; ++p) {
    const std::string session = "p" + std::to_string(p);
    pw::Result<std::string> t =
        credentials.Add("node " + session, pw::CredentialRole::kCapture, {session});
    if (!t) return t.error();
    node_tokens.push_back(*t);
    for (int v = 0; v < viewers_per; ++v) {
      pw::Result<std::string> f =
          credentials.Add("family " + session, pw::CredentialRole::kFamily, {session});
      if (!f) return f.error();
      viewer_tokens.push_back(*f);
    }
  }
  if (pw::Status s = credentials.Save(work / "credentials"); !s) return s.error();

  // The sources are simulated before anything starts, so no node waits for another's.
  std::vector<std::unique_ptr<pw::SampleSource>> sources;
  std::vector<std::unique_ptr<pw::Spool>> spools;
  for (int p = 0; p < patients; ++p) {
    pw::SimulationOptions sim;
    sim.take = take;
    sim.skeleton_dir = POSEWATCH_SKELETON_DIR;
    sim.seed = static_cast<uint64_t>(p + 1);
    pw::Result<std::unique_ptr<pw::SampleSource>> src = pw::CreateSimulatedSource(sim);
    if (!src) return src.error();
    pw::Result<std::unique_ptr<pw::Spool>> spool =
        pw::Spool::Open(work / ("spool" + std::to_string(p)));
    if (!spool) return spool.error();
    sources.push_back(std::move(*src));
    spools.push_back(std::move(*spool));
  }

  const bool relay = !nats_url.empty();
  const auto cluster = [&](const char* name) {
    return relay ? std::vector<std::string>{"--nats", nats_url, "--nats-name", name}
                 : std::vector<std::string>{};
  };
  pw::Result<Server> server =
      StartServer(server_bin, server_cpu, work, db, cache, tls, cluster("bench-a"));
  if (!server) return server.error();
  const double idle_rss = ResidentBytes(server->pid);
  // B, which only has viewers.
  std::optional<Server> viewers_server;
  if (relay) {
    pw::Result<Server> b = StartServer(server_bin, relay_cpu, work / "b", db, cache, tls,
                                       cluster("bench-b"), work / "credentials");
    if (!b) {
      kill(server->pid, SIGKILL);
      waitpid(server->pid, nullptr, 0);
      return b.error();
    }
    viewers_server = *b;
  }
  // With --relay every other viewer is B's.
  const auto relayed = [&](size_t v) { return relay && v % 2 == 1; };

  const std::shared_ptr<asio::ssl::context> client_tls = tls ? tls->client : nullptr;
  std::vector<std::unique_ptr<pw::ViewerLink>> links;
  for (size_t v = 0; v < viewer_tokens.size(); ++v) {
    const std::string& port = relayed(v) ? viewers_server->port : server->port;
    pw::LinkOptions lo{{{{"127.0.0.1", port}, client_tls}},
                       "p" + std::to_string(v / static_cast<size_t>(viewers_per)),
                       viewer_tokens[v]};
    links.push_back(std::make_unique<pw::ViewerLink>(lo, nullptr));
    links.back()->Start();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  Level level;
  level.patients = patients;
  level.viewers = viewers_per;
  level.tls = tls != nullptr;
  std::vector<pw::CaptureResult> results(patients);
  std::vector<std::string> failures(patients);
  volatile std::sig_atomic_t never = 0;
  const double cpu0 = CpuSeconds(), server_cpu0 = ProcessCpuSeconds(server->pid);
  const double relay_cpu0 = viewers_server ? ProcessCpuSeconds(viewers_server->pid) : 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::atomic<int> running{patients};
  std::vector<std::thread> nodes;
  for (int p = 0; p < patients; ++p) {
    nodes.emplace_back([&, p] {
      // Patients do not start in step: spread over RAMP seconds, the nodes'
      // batches do not all land at the same instant (as they never would).
      std::this_thread::sleep_for(std::chrono::duration<double>(ramp * p / patients));
      pw::UplinkOptions uo;
      uo.servers = {{{"127.0.0.1", server->port}, client_tls}};
      uo.session = "p" + std::to_string(p);
      uo.token = node_tokens[p];
      pw::Result<pw::CaptureResult> r = pw::RunCapture(
          sources[p].get(), spools[p].get(), nullptr, uo, [](const std::string&) {}, &never);
      if (!r) {
        failures[p] = r.error().message;
      } else {
        results[p] = *r;
      }
      --running;
    });
  }
  double peak_rss = idle_rss;
  while (running > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    peak_rss = std::max(peak_rss, ResidentBytes(server->pid));
  }
  for (auto& t : nodes) t.join();
  level.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  level.load_cpu = (CpuSeconds() - cpu0) / level.wall_s;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the last poses reach viewers

  std::vector<double> latencies[2];  // direct, relayed
  for (size_t v = 0; v < links.size(); ++v) {
    const std::vector<double> lat = links[v]->Latencies();
    latencies[relayed(v)].insert(latencies[relayed(v)].end(), lat.begin(), lat.end());
    (relayed(v) ? level.relayed_poses_received : level.poses_received) +=
        links[v]->Snapshot().poses;
    links[v]->Stop();
  }
  level.viewer_p50_ms = pw::Percentile(latencies[0], 0.5);
  level.viewer_p99_ms = pw::Percentile(latencies[0], 0.99);
  level.relay = relay;
  if (viewers_server) {
    level.relay_server_cpu = (ProcessCpuSeconds(viewers_server->pid) - relay_cpu0) / level.wall_s;
  }
  level.relayed_p50_ms = pw::Percentile(latencies[1], 0.5);
  level.relayed_p99_ms = pw::Percentile(latencies[1], 0.99);
  if (viewers_server) {
    kill(viewers_server->pid, SIGTERM);
    waitpid(viewers_server->pid, nullptr, 0);
  }
  level.server_cpu = (ProcessCpuSeconds(server->pid) - server_cpu0) / level.wall_s;
  // The server writes its counters as it stops (read with at(): a missing
  // field is an error, not a default).
  kill(server->pid, SIGTERM);
  int status = 0;
  waitpid(server->pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return pw::Error{"posewatch-server did not stop cleanly (status " + std::to_string(status) +
                     "); see " + (work / "server.log").string()};
  }
  pw::Result<std::string> text = pw::ReadFile(work / "stats.json");
  if (!text) return text.error();
  const nlohmann::json stats = nlohmann::json::parse(*text, nullptr, false);
  if (stats.is_discarded() || !stats.contains("sessions")) {
    return pw::Error{(work / "stats.json").string() + ": not the server's stats"};
  }

  for (int p = 0; p < patients; ++p) {
    level.sent += results[p].produced;
    if (!failures[p].empty() || !results[p].finished) ++level.unfinished;
  }
  // The simulated set: 5 remotes at 100 Hz.
  level.take_s = static_cast<double>(level.sent) / 500.0 / std::max(patients, 1);
  double staged = 0;
  try {
    for (const auto& [id, s] : stats.at("sessions").items()) {
      level.stored += s.at("samples").get<uint64_t>();
      level.batches += s.at("batches").get<uint64_t>();
      level.poses += s.at("poses").get<uint64_t>();
      level.dropped += s.at("dropped_poses").get<uint64_t>();
      level.worst_lag_s = std::max(level.worst_lag_s, s.at("worst_lag_s").get<double>());
      for (const auto& [stage, seconds] : s.at("stage_seconds").items()) {
        level.stage_share[stage] += seconds.get<double>() / level.wall_s;
        staged += seconds.get<double>() / level.wall_s;
      }
    }
    level.p50_ms = stats.at("pose_latency_ms").at("p50").get<double>();
    level.p99_ms = stats.at("pose_latency_ms").at("p99").get<double>();
  } catch (const nlohmann::json::exception& e) {
    return pw::Error{(work / "stats.json").string() + ": " + e.what()};
  }
  // What no stage counts: the event loop, the sockets, timers, the kernel.
  level.stage_share["other"] = std::max(0.0, level.server_cpu - staged);
  level.memory_per_patient_mb = (peak_rss - idle_rss) / patients / 1e6;
  // Not a level not held: the relay is broken.
  if (relay && viewer_tokens.size() > 1 && level.relayed_poses_received == 0) {
    return pw::Error{"no pose reached the viewers on the second server through NATS; see " +
                     (work / "b" / "server.log").string()};
  }

  std::ostringstream why;
  if (level.unfinished) why << level.unfinished << " nodes not fully acknowledged; ";
  if (level.stored != level.sent) {
    why << level.sent << " samples sent, " << level.stored << " stored; ";
  }
  if (level.worst_lag_s >= kMaxLagSeconds) why << "lag " << level.worst_lag_s << " s; ";
  if (level.p99_ms >= kMaxP99Ms) why << "p99 " << level.p99_ms << " ms; ";

  level.why = why.str();
  level.held = level.why.empty();
  fs::remove_all(work, ec);
  return level;
}

// One row of the table, and why a level was not held.
void Print(const Level& r) {
  std::string stages;
  for (const auto& [stage, share] : r.stage_share) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%s%s %.3f", stages.empty() ? "" : ", ", stage.c_str(), share);
    stages += buf;
  }
  std::printf("%-8d %-7d %-9s %-5s %8.3f %8.2f %8.2f %8.2f %9.2f %9.2f %8.2f %8.1f  %s\n",
              r.patients, r.viewers, r.tls ? "TLS" : "plaintext", r.held ? "yes" : "no",
              r.worst_lag_s, r.p50_ms, r.p99_ms, r.viewer_p99_ms, r.server_cpu, r.load_cpu,
              r.memory_per_patient_mb, r.batches / r.wall_s / r.patients, stages.c_str());
  if (r.relay) {
    std::printf(
        "         viewers direct: p50 %.2f, p99 %.2f ms (%llu poses); through NATS: p50 "
        "%.2f, p99 %.2f ms (%llu poses); p99 ratio %.2f; B busy %.2f cores\n",
        r.viewer_p50_ms, r.viewer_p99_ms, static_cast<unsigned long long>(r.poses_received),
        r.relayed_p50_ms, r.relayed_p99_ms,
        static_cast<unsigned long long>(r.relayed_poses_received),
        r.viewer_p99_ms > 0 ? r.relayed_p99_ms / r.viewer_p99_ms : 0.0, r.relay_server_cpu);
  }
  if (!r.held) std::printf("         not held: %s\n", r.why.c_str());
  if (r.load_cpu > 0.9) {
    std::printf("         the load core was %.0f%% busy: the load, not the server, may limit\n",
                r.load_cpu * 100);
  }
  std::fflush(stdout);
}

nlohmann::ordered_json ToJson(const Level& r) {
  nlohmann::ordered_json j;
  j["patients"] = r.patients;
  j["viewers_per_patient"] = r.viewers;
  j["link"] = r.tls ? "tls" : "plaintext";
  j["held"] = r.held;
  j["not_held"] = r.why;
  j["take_s"] = r.take_s;
  j["wall_s"] = r.wall_s;
  j["samples_sent"] = r.sent;
  j["samples_stored"] = r.stored;
  j["batches_per_patient_s"] = r.batches / r.wall_s / r.patients;
  j["unfinished_nodes"] = r.unfinished;
  j["worst_lag_s"] = r.worst_lag_s;
  j["pose_latency_p50_ms"] = r.p50_ms;
  j["pose_latency_p99_ms"] = r.p99_ms;
  j["viewer_latency_p50_ms"] = r.viewer_p50_ms;
  j["viewer_latency_p99_ms"] = r.viewer_p99_ms;
  if (r.relay) {
    j["relayed_viewer_latency_p50_ms"] = r.relayed_p50_ms;
    j["relayed_viewer_latency_p99_ms"] = r.relayed_p99_ms;
    j["relayed_poses_received"] = r.relayed_poses_received;
    j["relay_server_cores"] = r.relay_server_cpu;
  }
  j["poses"] = r.poses;
  j["poses_received"] = r.poses_received;
  j["dropped_poses"] = r.dropped;
  j["server_cores"] = r.server_cpu;
  j["load_core"] = r.load_cpu;
  j["memory_per_patient_mb"] = r.memory_per_patient_mb;
  j["stage_cores"] = r.stage_share;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"capacity benchmark: patients one server core holds in real time"};
  std::vector<int> levels = {10, 20, 30, 40, 50, 60, 70, 80};
  int viewers_per = 0, server_cpu = 0, load_cpu = 1, relay_cpu = -1;
  std::string db = std::string(POSEWATCH_MOCAP_DIR) + "/cmu-cc";
  std::string take = std::string(POSEWATCH_MOCAP_DIR) + "/cmu-cc/001_01.bvh";
  std::string server_bin = POSEWATCH_SERVER_BIN, json_path;
  bool keep_going = false, tls_only = false, compare_tls = false, relay = false;
  double ramp = 1;
  app.add_option("--patients", levels, "the levels of N tried, in order")->delimiter(',');
  app.add_option("--viewers-per-patient", viewers_per)->capture_default_str();
  app.add_option("--server-cpu", server_cpu, "the core the server is pinned to")
      ->capture_default_str();
  app.add_option("--load-cpu", load_cpu, "the core the capture nodes and viewers run on")
      ->capture_default_str();
  app.add_option("--db", db)->capture_default_str();
  app.add_option("--take", take, "the take every patient simulates")->capture_default_str();
  app.add_option("--server", server_bin, "the posewatch-server binary")->capture_default_str();
  app.add_option("--json", json_path);
  app.add_option("--ramp", ramp, "seconds over which the nodes start, one after another")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_flag("--keep-going", keep_going, "run every level, not only up to the first not held");
  app.add_flag("--tls", tls_only, "TLS on every link");
  app.add_flag("--compare-tls", compare_tls,
               "each level in plaintext, TLS, TLS, plaintext; held when all four are")
      ->excludes("--tls");
  app.add_flag("--relay", relay,
               "a cluster: nats-server (on the load core) and a second server (--relay-cpu) with "
               "every other viewer, which gets the poses through NATS");
  app.add_option("--relay-cpu", relay_cpu,
                 "the core of the second server (--relay; default: the server's)");
  CLI11_PARSE(app, argc, argv);
  if (relay_cpu < 0) relay_cpu = server_cpu;
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  if (cpus < 2) {
    std::fprintf(stderr, "the server and the load need a core each; this machine has %ld\n", cpus);
    return 77;  // skipped (ctest's SKIP_RETURN_CODE)
  }
  if (server_cpu == load_cpu || server_cpu >= cpus || load_cpu >= cpus) {
    std::fprintf(stderr, "--server-cpu and --load-cpu must be two of this machine's %ld cores\n",
                 cpus);
    return 1;
  }
  if (!PinTo(load_cpu)) return std::fprintf(stderr, "cannot pin to core %d\n", load_cpu), 1;

  const fs::path base =
      fs::temp_directory_path() / ("posewatch-bench-capacity-" + std::to_string(::getpid()));
  const std::string cache = (base / "db.cache").string();
  fs::create_directories(base);
  std::optional<Tls> tls;
  if (tls_only || compare_tls) {
    pw::Result<Tls> t = MakeTls(base / "certs");
    if (!t) return std::fprintf(stderr, "%s\n", t.error().message.c_str()), 1;
    tls = std::move(*t);
  }
  if (pw::Status s = MakeCache(server_bin, server_cpu, base / "run", db, cache); !s) {
    return std::fprintf(stderr, "making the database cache: %s\n", s.error().message.c_str()), 1;
  }
  std::optional<Nats> nats;
  if (relay) {
    pw::Result<Nats> n = StartNats(load_cpu, base / "nats");
    if (!n) return std::fprintf(stderr, "%s\n", n.error().message.c_str()), 1;
    nats = *n;
  }
  std::vector<const Tls*> links = {tls_only ? &*tls : nullptr};
  if (compare_tls) links = {nullptr, &*tls, &*tls, nullptr};
  nlohmann::ordered_json report = nlohmann::ordered_json::array();
  int held = 0, rc = 0;
  std::printf("%-8s %-7s %-9s %-5s %8s %8s %8s %8s %9s %9s %8s %8s  %s\n", "patients", "viewers",
              "link", "held", "lag_s", "p50_ms", "p99_ms", "view_p99", "srv_cores", "load_core",
              "MB/pat", "batch/s", "seconds of the server core per second, by stage");
  for (int n : levels) {
    bool level_held = true;
    // Mean p99s, plaintext [0] and TLS [1].
    double p99s[2] = {0, 0}, view_p99s[2] = {0, 0};
    for (const Tls* link : links) {
      pw::Result<Level> r = RunLevel(server_bin, server_cpu, relay_cpu, n, viewers_per, ramp,
                                     base / "run", db, cache, take, link, nats ? nats->url : "");
      if (!r) {
        std::fprintf(stderr, "N = %d: %s\n", n, r.error().message.c_str());
        rc = 1;
        break;
      }
      Print(*r);
      report.push_back(ToJson(*r));
      level_held = level_held && r->held;
      p99s[r->tls] += r->p99_ms / 2;
      view_p99s[r->tls] += r->viewer_p99_ms / 2;
    }
    if (rc != 0) break;
    if (compare_tls && p99s[0] > 0) {
      std::printf("         p99 TLS / plaintext: %.2f (pose)", p99s[1] / p99s[0]);
      if (view_p99s[0] > 0) std::printf(", %.2f (viewer)", view_p99s[1] / view_p99s[0]);
      std::printf("\n");
    }
    if (level_held) held = std::max(held, n);
    if (!level_held && !keep_going) break;
  }
  std::printf("largest N held: %d patients on one server core (%d viewers each)\n", held,
              viewers_per);
  if (!json_path.empty()) std::ofstream(json_path) << report.dump(2) << "\n";
  if (nats) {
    kill(nats->pid, SIGTERM);
    waitpid(nats->pid, nullptr, 0);
  }
  std::error_code ec;
  fs::remove_all(base, ec);
  return rc;
}
