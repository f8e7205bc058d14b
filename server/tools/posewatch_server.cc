// posewatch-server: capture nodes and viewers on one TCP port, one live
// reconstruction session per patient, recordings in the data folder.
//
//   posewatch-server --listen 127.0.0.1:7420 --db DIR [--db DIR ...] --data DIR --credentials FILE
//   posewatch-server credentials add --file FILE --name NAME --role ROLE --session ID [--session
//   ID] posewatch-server credentials list --file FILE posewatch-server credentials revoke --file
//   FILE ID
//
// SIGHUP reloads the credentials: connections whose credential was revoked
// are closed, everyone else stays.

#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <random>
#include <thread>

#include <sys/resource.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/util/config_file.h"
#include "common/util/install_paths.h"
#include "proto/vmc/vmc_sender.h"
#include "server/cluster/jetstream_samples.h"
#include "server/cluster/nats_credential_counts.h"
#include "server/cluster/nats_relay.h"
#include "server/cluster/session_leases.h"
#include "server/database/database_cache.h"
#include "server/net/reconstruction_server.h"

namespace pw = posewatch;

namespace {

// `credentials add|list|revoke`: the file is created owner-only, and a new
// token is printed once, alone on standard output, so a script can keep it.
int Credentials(CLI::App* add, CLI::App* list, CLI::App* revoke, const std::string& file,
                const std::string& name, const std::string& role,
                const std::vector<std::string>& sessions, const std::string& id) {
  auto fail = [](const std::string& m) {
    std::fprintf(stderr, "posewatch-server credentials: %s\n", m.c_str());
    return 1;
  };
  pw::Result<pw::Credentials> c = std::filesystem::exists(file)
                                      ? pw::Credentials::Load(file)
                                      : pw::Result<pw::Credentials>(pw::Credentials());
  if (!c) return fail(c.error().message);
  if (list->parsed()) {
    std::printf("%-16s %-8s %-8s %-20s %-24s %s\n", "id", "role", "state", "created", "name",
                "sessions");
    for (const pw::Credential& cr : c->all()) {
      std::string covered;
      for (const std::string& s : cr.sessions) covered += (covered.empty() ? "" : ",") + s;
      std::printf("%-16s %-8s %-8s %-20s %-24s %s\n", cr.id.c_str(),
                  std::string(pw::RoleName(cr.role)).c_str(), cr.revoked ? "revoked" : "active",
                  cr.created.c_str(), cr.name.c_str(), covered.c_str());
    }
    return 0;
  }
  std::string token;
  if (add->parsed()) {
    pw::Result<pw::CredentialRole> r = pw::ParseRole(role);
    if (!r) return fail("--role: " + r.error().message);
    pw::Result<std::string> t = c->Add(name, *r, sessions);
    if (!t) return fail(t.error().message);
    token = *t;
  } else if (revoke->parsed()) {
    if (pw::Status s = c->Revoke(id); !s) return fail(s.error().message);
  }
  if (pw::Status s = c->Save(file); !s) return fail(s.error().message);
  if (!token.empty()) {
    std::fprintf(stderr, "credential %s added to %s; its token (shown once, give it to %s):\n",
                 c->all().back().id.c_str(), file.c_str(), name.c_str());
    std::printf("%s\n", token.c_str());
  } else {
    std::fprintf(stderr, "credential %s revoked in %s; reload the server (SIGHUP) to apply\n",
                 id.c_str(), file.c_str());
  }
  return 0;
}

// Every session's counters, for `--stats`: monitoring reads it, and so
// does posewatch-bench-capacity.
std::string StatsJson(const std::vector<std::pair<std::string, pw::SessionCounters>>& counters) {
  nlohmann::ordered_json j;
  j["time_us"] = pw::WallClockMicros();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  j["cpu_seconds"] = usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
                     (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) * 1e-6;
  const auto latency = [](const pw::LatencyHistogram& h) {
    return nlohmann::ordered_json{{"count", h.count()},
                                  {"p50", h.Percentile(0.5) * 1e3},
                                  {"p99", h.Percentile(0.99) * 1e3},
                                  {"max", h.max() * 1e3}};
  };
  pw::LatencyHistogram all;  // every session's poses together
  for (const auto& [id, c] : counters) all.Merge(c.pose_latency);
  j["pose_latency_ms"] = latency(all);
  nlohmann::ordered_json& sessions = j["sessions"];
  sessions = nlohmann::ordered_json::object();
  for (const auto& [id, c] : counters) {
    nlohmann::ordered_json& s = sessions[id];
    s["samples"] = c.samples;
    s["batches"] = c.batches;
    s["duplicates"] = c.duplicates;
    s["refused"] = c.refused;
    s["frames"] = c.frames;
    s["poses"] = c.poses;
    s["dropped_poses"] = c.dropped_poses;
    s["peak_queue"] = c.peak_queue;
    s["worst_lag_s"] = c.worst_lag_s;
    s["pose_latency_ms"] = latency(c.pose_latency);
    c.stages.ForEach([&](const char* name, double seconds) { s["stage_seconds"][name] = seconds; });
  }
  return j.dump(1) + "\n";
}

// Written beside and renamed over PATH, so a reader never sees half of it;
// not synced: it is a view of the moment, remade every second.
void WriteStats(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text;
    if (!out.flush()) return spdlog::warn("--stats {}: cannot write", tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) spdlog::warn("--stats {}: {}", path, ec.message());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch-server: live whole-body reconstruction for capture nodes and viewers"};
  std::string listen = "127.0.0.1:7420", data = "posewatch-data", credentials_file, port_file;
  std::vector<std::string> db_dirs;
  std::string method = "ciolng", sensors = "5", features = "acc+ori", cache;
  std::string skeletons = posewatch::DefaultSkeletonDir();
  app.add_option("--listen", listen,
                 "HOST:PORT to accept capture nodes and viewers on (port 0: any)")
      ->capture_default_str();
  app.add_option("--db", db_dirs, "Database takes (BVH files, recursively)");
  app.add_option("--data", data, "Folder for session recordings")->capture_default_str();
  app.add_option("--credentials", credentials_file,
                 "Who may connect (see `credentials`); owner-readable only");
  app.add_option("--method", method, "mean-pose, knn, olng or ciolng")->capture_default_str();
  app.add_option("--sensors", sensors, "Sensor set the capture nodes wear")->capture_default_str();
  app.add_option("--features", features, "acc, acc+gyro or acc+ori")->capture_default_str();
  app.add_option("--cache", cache, "Database cache file ('-' for none)");
  size_t max_other_sets = 4;
  app.add_option("--max-other-sets", max_other_sets,
                 "Databases made for capture nodes wearing another set than --sensors")
      ->capture_default_str();
  app.add_option("--skeletons", skeletons, "Folder of skeleton mapping files")
      ->capture_default_str();
  app.add_option("--port-file", port_file, "Write the port listened on to this file");
  std::string stats_file;
  app.add_option("--stats", stats_file,
                 "Write every session's counters (samples, latency, seconds per stage) to this "
                 "JSON file once a second");
  std::string tls_cert, tls_key;
  bool insecure_loopback = false;
  app.add_option("--tls-cert", tls_cert, "PEM certificate chain the server presents");
  app.add_option("--tls-key", tls_key, "PEM private key of that certificate");
  app.add_flag("--insecure-loopback", insecure_loopback,
               "no TLS: only when listening on 127.0.0.1, for development");
  // Limits (docs/security.md): what a peer gets before and after its hello.
  pw::ServerOptions options;
  CLI::Option_group* limits = app.add_option_group("Limits");
  const auto limit = [&](const char* name, auto* value, const char* help, auto low, auto high) {
    limits->add_option(name, *value, help)->check(CLI::Range(low, high))->capture_default_str();
  };
  limit("--max-unauthenticated", &options.max_unauthenticated,
        "connections that have not said hello yet, in all", size_t{1}, size_t{100000});
  limit("--max-unauthenticated-per-address", &options.max_unauthenticated_per_address,
        "of those, from one address", size_t{1}, size_t{100000});
  limit("--hello-max-bytes", &options.hello_max_bytes, "the largest first frame", size_t{1024},
        size_t{1} << 20);
  limit("--hello-timeout", &options.hello_timeout_seconds,
        "seconds a connection may take to say hello", 0.5, 300.0);
  limit("--idle-timeout", &options.idle_timeout_seconds, "seconds a silent peer is kept", 1.0,
        3600.0);
  limit("--viewer-queue", &options.viewer_queue,
        "poses a slow viewer may fall behind before it is dropped", size_t{1}, size_t{100000});
  app.add_option("--sync-interval", options.session.sync_interval_seconds,
                 "seconds a stored sample may wait for the fsync that makes it safe, and so its "
                 "acknowledgement; one fsync covers every sample of the session since the last")
      ->check(CLI::Range(0.001, 5.0))
      ->capture_default_str();
  app.add_option("--reconstruction-threads", options.reconstruction_threads,
                 "threads reconstructing every session's frames in turn (0: one per core the "
                 "server may use)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--max-patients", options.max_patients,
                 "patients whose capture node may be connected at once (0: any number); one "
                 "more is refused busy and goes on to its next server")
      ->check(CLI::Range(size_t{0}, size_t{100000}))
      ->capture_default_str();
  std::vector<std::string> vmc;
  app.add_option("--vmc", vmc,
                 "SESSION=HOST[:PORT]: that session's poses also go to an avatar tool over VMC "
                 "(port 39539 when left out); repeat for more sessions");
  // The cluster (docs/cluster.md): samples replicated in JetStream before
  // they are acknowledged, and one server at a time owning a session.
  std::vector<std::string> nats_urls;
  pw::JetStreamOptions nats;
  pw::LeaseOptions lease;
  CLI::Option_group* cluster = app.add_option_group("Cluster");
  cluster
      ->add_option("--nats", nats_urls,
                   "nats://HOST:PORT of NATS servers with JetStream: every sample is also "
                   "stored in their stream before the capture node is told it is safe, and "
                   "one server at a time owns a session (several: another option, or "
                   "URL,URL,...)")
      ->delimiter(',');
  cluster->add_option("--nats-replicas", nats.replicas, "copies the stream keeps (3 on a cluster)")
      ->check(CLI::Range(1, 5))
      ->capture_default_str();
  cluster
      ->add_option("--nats-timeout", nats.publish_timeout_seconds,
                   "seconds a sample may wait for the stream before the node is refused")
      ->check(CLI::Range(0.1, 60.0))
      ->capture_default_str();
  cluster
      ->add_option("--nats-lease", lease.lease_seconds,
                   "seconds after which a dead server's sessions may be taken by another")
      ->check(CLI::Range(3.0, 60.0))
      ->capture_default_str();
  cluster->add_option("--nats-name", lease.owner,
                      "this server's name in the cluster, unique (default: HOST:PID:RANDOM)");
  CLI::App* creds = app.add_subcommand("credentials", "add, list or revoke credentials");
  creds->require_subcommand(1);
  std::string cred_file, cred_name, cred_role, cred_id;
  std::vector<std::string> cred_sessions;
  CLI::App* add = creds->add_subcommand("add", "a new credential; prints its token once");
  CLI::App* list = creds->add_subcommand("list", "every credential");
  CLI::App* revoke = creds->add_subcommand("revoke", "revoke one (by id)");
  for (CLI::App* c : {add, list, revoke}) {
    c->add_option("--file", cred_file, "the credentials file")->required();
  }
  add->add_option("--name", cred_name, "the person or device")->required();
  add->add_option("--role", cred_role, "capture, clinic or family")->required();
  add->add_option("--session", cred_sessions, "a session it covers ('*': all, clinic only)")
      ->required();
  revoke->add_option("id", cred_id, "the credential's id")->required();
  pw::ConfigFile config(&app, "/etc/posewatch/server.toml");
  if (const int rc = config.Parse(argc, argv); rc >= 0) return rc;
  if (creds->parsed()) {
    return Credentials(add, list, revoke, cred_file, cred_name, cred_role, cred_sessions, cred_id);
  }
  if (db_dirs.empty() || credentials_file.empty()) {
    spdlog::error(
        "--db and --credentials are required, on the command line or in the --config file (or: "
        "posewatch-server credentials ...)");
    return 1;
  }

  auto fail = [](const std::string& m) {
    spdlog::error("{}", m);
    return 1;
  };
  pw::Result<pw::HostPort> hp = pw::ParseHostPort(listen);
  if (!hp) return fail("--listen" + config.Where("listen") + ": " + hp.error().message);
  pw::Result<pw::Credentials> credentials = pw::Credentials::Load(credentials_file);
  if (!credentials) return fail(credentials.error().message + config.Where("credentials"));
  if (credentials->all().empty()) {
    return fail(credentials_file + ": no credentials (add one: posewatch-server credentials add)");
  }
  if (tls_cert.empty() != tls_key.empty()) return fail("--tls-cert and --tls-key go together");
  std::shared_ptr<asio::ssl::context> tls;
  if (!tls_cert.empty()) {
    pw::Result<std::shared_ptr<asio::ssl::context>> c = pw::ServerTlsContext(tls_cert, tls_key);
    if (!c) return fail(c.error().message);
    tls = *c;
  } else if (!insecure_loopback) {
    return fail(
        "no TLS: give --tls-cert FILE --tls-key FILE (or --insecure-loopback on 127.0.0.1)");
  } else if (!pw::IsLoopback(hp->host)) {
    return fail("--insecure-loopback: " + hp->host + " is not a loopback address");
  }
  pw::Result<pw::Method> m = pw::ParseMethod(method);
  if (!m) return fail("--method" + config.Where("method") + ": " + m.error().message);
  pw::Result<pw::FeatureSet> fs = pw::ParseFeatureSet(features);
  if (!fs) return fail("--features" + config.Where("features") + ": " + fs.error().message);
  for (const std::string& v : vmc) {
    const size_t eq = v.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == v.size()) {
      return fail("--vmc" + config.Where("vmc") + ": '" + v + "' is not SESSION=HOST[:PORT]");
    }
    if (!options.vmc.emplace(v.substr(0, eq), v.substr(eq + 1)).second) {
      return fail("--vmc" + config.Where("vmc") + ": session " + v.substr(0, eq) + " twice");
    }
    // Well formed, or refused; whether the name resolves is found at start.
    if (pw::Status s = pw::VmcSender::Parse(v.substr(eq + 1)); !s) {
      return fail("--vmc" + config.Where("vmc") + ": " + s.error().message);
    }
  }
  if (config.check()) {
    std::printf("%s", config.Effective().c_str());
    return 0;
  }

  pw::DatabaseParams params;
  params.sensors = sensors;
  params.features = *fs;
  std::vector<std::filesystem::path> folders(db_dirs.begin(), db_dirs.end());
  pw::Result<pw::OpenedDatabase> opened = pw::OpenDatabase(folders, params, skeletons, cache);
  if (!opened) return fail(opened.error().message);
  spdlog::info("database: {} frames of {} takes ({}, {:.2f} s)", opened->db.frame_count,
               opened->db.takes.size(), opened->from_cache ? "from cache" : "built",
               opened->seconds);

  // Absolute, so the folders in the history name the same place from any working directory.
  data = std::filesystem::absolute(data).lexically_normal().string();
  pw::Result<std::unique_ptr<pw::HistoryStore>> history = pw::HistoryStore::Open(data);
  if (!history) return fail(history.error().message);
  options.session.history = history->get();
  options.listen = *hp;
  options.tls = tls;
  options.session.reconstructor.method = *m;
  options.session.data_dir = data;
  std::unique_ptr<pw::NatsConnection> nats_connection;
  std::unique_ptr<pw::JetStreamSamples> stream;
  std::unique_ptr<pw::SessionLeases> leases;
  std::unique_ptr<pw::NatsRelay> relay;
  std::unique_ptr<pw::NatsCredentialCounts> credential_counts;
  if (!nats_urls.empty()) {
    // NATS not there yet, or its JetStream not answering (a new cluster
    // electing its leader): said, and tried again every second, with nothing
    // listened to meanwhile. Once it answers, settings that differ from this
    // server's stop it.
    for (const std::string& url : nats_urls) {
      // Waited for below: a mistyped address must not look like a NATS that is away.
      const size_t scheme = url.find("://"), port = url.rfind(':');
      const std::string protocol = url.substr(0, scheme);
      if (scheme == std::string::npos || (protocol != "nats" && protocol != "tls") ||
          port <= scheme + 3 || port + 1 >= url.size() ||
          url.find_first_not_of("0123456789", port + 1) != std::string::npos) {
        return fail("--nats" + config.Where("nats") + ": '" + url +
                    "' is not nats://HOST:PORT (or tls://HOST:PORT)");
      }
    }
    if (lease.owner.empty()) {
      char host[256] = "";
      gethostname(host, sizeof host - 1);
      // With a random part: two containers may share a host name and a pid.
      lease.owner = std::string(host) + ":" + std::to_string(getpid()) + ":" +
                    std::to_string(std::random_device()() % 100000);
    }
    lease.replicas = nats.replicas;
    // What NATS cannot do yet is waited for: it is not there, its JetStream
    // does not answer (a new cluster electing its leader), or it has too few
    // nodes for the copies asked for. Said every 30 s, tried every second,
    // no one accepted meanwhile. What waiting will not change (settings that
    // differ from this server's) stops it.
    auto said = std::chrono::steady_clock::time_point();
    for (;;) {
      bool lasting = false;
      pw::Status ready;
      if (!nats_connection) {
        pw::Result<std::unique_ptr<pw::NatsConnection>> nc = pw::NatsConnection::Connect(nats_urls);
        ready = nc ? (*nc)->JetStreamAnswers() : pw::Status(nc.error());
        if (ready) nats_connection = std::move(*nc);
      }
      if (ready && !stream) {
        pw::Result<std::unique_ptr<pw::JetStreamSamples>> js =
            pw::JetStreamSamples::Create(*nats_connection, nats, &lasting);
        ready = js ? pw::Status() : pw::Status(js.error());
        if (js) stream = std::move(*js);
      }
      if (ready && !leases) {
        pw::Result<std::unique_ptr<pw::SessionLeases>> l =
            pw::SessionLeases::Create(*nats_connection, lease, &lasting);
        ready = l ? pw::Status() : pw::Status(l.error());
        if (l) leases = std::move(*l);
      }
      if (ready) break;
      if (lasting) return fail("--nats" + config.Where("nats") + ": " + ready.error().message);
      const auto now = std::chrono::steady_clock::now();
      if (now - said >= std::chrono::seconds(30)) {
        spdlog::warn("--nats{}: {}; trying again every second, accepting no one meanwhile",
                     config.Where("nats"), ready.error().message);
        said = now;
      }
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    options.session.replicas = stream.get();
    options.owners = leases.get();
    // Viewers of a session may be on any server: they see the capture server's.
    relay = std::make_unique<pw::NatsRelay>(*nats_connection, lease.owner,
                                            [](const std::string& s) { spdlog::warn("{}", s); });
    options.session.relay = relay.get();
    // A credential's connections are counted over the cluster's servers.
    pw::Result<std::unique_ptr<pw::NatsCredentialCounts>> counted =
        pw::NatsCredentialCounts::Create(*nats_connection, lease.owner,
                                         [](const std::string& s) { spdlog::warn("{}", s); });
    if (!counted) return fail(counted.error().message);
    credential_counts = std::move(*counted);
    options.credential_counts = credential_counts.get();
    spdlog::info("cluster: samples replicated in JetStream at {} ({} copies); sessions owned as {}",
                 nats_connection->urls(), nats.replicas, lease.owner);
  }
  asio::io_context io;
  // Nodes wearing another set of remotes get its database, made on first use.
  pw::DatabaseSets dbs(
      opened->db, {folders, params, skeletons, cache},
      [](const std::string& s) { spdlog::info("{}", s); }, max_other_sets);
  pw::ReconstructionServer server(io, dbs, std::move(*credentials), options,
                                  [](const std::string& s) { spdlog::info("{}", s); });
  if (pw::Status s = server.Start(); !s) return fail(s.error().message);
  spdlog::info("listening on {}:{} (capture nodes and viewers), recordings in {}", hp->host,
               server.port(), data);
  if (!port_file.empty()) std::ofstream(port_file) << server.port() << "\n";

  asio::steady_timer stats_timer(io);
  std::function<void()> write_stats = [&] {
    WriteStats(stats_file, StatsJson(server.counters()));
    stats_timer.expires_after(std::chrono::seconds(1));
    stats_timer.async_wait([&](std::error_code ec) {
      if (!ec) write_stats();
    });
  };
  if (!stats_file.empty()) write_stats();

  asio::signal_set reload(io, SIGHUP);
  std::function<void()> await_reload = [&] {
    reload.async_wait([&](std::error_code ec, int) {
      if (ec) return;
      pw::Result<pw::Credentials> fresh = pw::Credentials::Load(credentials_file);
      if (!fresh) {
        spdlog::error("SIGHUP: {}; keeping the credentials in use", fresh.error().message);
      } else {
        spdlog::info("SIGHUP: {} credentials reloaded from {}", fresh->all().size(),
                     credentials_file);
        server.Reload(std::move(*fresh));
      }
      await_reload();
    });
  };
  await_reload();
  asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](std::error_code, int sig) {
    spdlog::info("signal {}: writing the takes in progress and stopping", sig);
    server.Stop();
    reload.cancel();
    stats_timer.cancel();
    // Let the last messages go out, then end.
    auto timer = std::make_shared<asio::steady_timer>(io, std::chrono::milliseconds(500));
    timer->async_wait([&io, timer](std::error_code) { io.stop(); });
  });
  io.run();
  const auto counters = server.counters();
  for (const auto& [id, c] : counters) {
    std::string stages;
    c.stages.ForEach([&](const char* name, double seconds) {
      stages += fmt::format("{}{} {:.3f}", stages.empty() ? "" : ", ", name, seconds);
    });
    spdlog::info(
        "session {}: {} samples ({} duplicates, {} refused), {} frames, {} poses, {} dropped "
        "for slow viewers, worst lag {:.3f} s, pose latency p50 {:.2f} ms p99 {:.2f} ms; seconds "
        "by stage: {}",
        id, c.samples, c.duplicates, c.refused, c.frames, c.poses, c.dropped_poses, c.worst_lag_s,
        c.pose_latency.Percentile(0.5) * 1e3, c.pose_latency.Percentile(0.99) * 1e3, stages);
  }
  if (!stats_file.empty()) WriteStats(stats_file, StatsJson(counters));
  return 0;
}
