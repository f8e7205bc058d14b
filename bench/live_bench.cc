// posewatch-bench-live: one server in this process, N simulated patients
// streaming at 100 Hz in real time, M viewers spread over them. Measures
// what the live targets are about: the latency from a sample leaving the
// capture node to its pose reaching a viewer (the temporal filter's
// algorithmic delay not included: a pose carries the send time of the
// sample that completed it), samples lost, poses dropped, and whether every
// session stayed real-time.
//
//   posewatch-bench-live --patients 10 --viewers 100 [--take T.bvh] [--db DIR] [--json out.json]
//                        [--compare-tls]   the same again over TLS, in the same run

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench/percentile.h"
#include "capture_node/sources/simulated_source.h"
#include "capture_node/uplink/capture_loop.h"
#include "proto/tls_config.h"
#include "server/database/database_cache.h"
#include "server/net/reconstruction_server.h"
#include "viewer/link/viewer_link.h"

namespace pw = posewatch;

int main(int argc, char** argv) {
  CLI::App app{"live benchmark: patients x viewers on one server"};
  int patients = 10, viewers = 100;
  std::string db_dir = std::string(POSEWATCH_MOCAP_DIR) + "/cmu-cc";
  std::string take = std::string(POSEWATCH_MOCAP_DIR) + "/cmu-cc/001_01.bvh";
  std::string json_path, method = "ciolng";
  app.add_option("--patients", patients)->capture_default_str();
  app.add_option("--viewers", viewers)->capture_default_str();
  app.add_option("--db", db_dir)->capture_default_str();
  app.add_option("--take", take, "the take every patient simulates")->capture_default_str();
  app.add_option("--method", method)->capture_default_str();
  app.add_option("--json", json_path);
  bool compare_tls = false;
  app.add_flag("--compare-tls", compare_tls, "run again with TLS on every link, and report both");
  CLI11_PARSE(app, argc, argv);

  pw::DatabaseParams params;
  params.features = pw::FeatureSet::kAccOri;
  pw::Result<pw::OpenedDatabase> db = pw::OpenDatabase({db_dir}, params, POSEWATCH_SKELETON_DIR);
  if (!db) return std::fprintf(stderr, "%s\n", db.error().message.c_str()), 1;
  // One capture device per patient and one credential per viewer, as people have.
  pw::Credentials credentials;
  std::vector<std::string> capture_tokens, viewer_tokens;
  for (int i = 0; i < patients + viewers; ++i) {
    const bool node = i < patients;
    const std::string session = "p" + std::to_string(node ? i : (i - patients) % patients);
    pw::Result<std::string> t = credentials.Add(
        (node ? "node " : "viewer ") + std::to_string(i),
        node ? pw::CredentialRole::kCapture : pw::CredentialRole::kFamily, {session});
    if (!t) return std::fprintf(stderr, "%s\n", t.error().message.c_str()), 1;
    (node ? capture_tokens : viewer_tokens).push_back(*t);
  }
  pw::Result<pw::Method> m = pw::ParseMethod(method);
  if (!m) return std::fprintf(stderr, "%s\n", m.error().message.c_str()), 1;

  nlohmann::ordered_json report;
  auto run = [&](bool tls) -> int {
    const auto work = std::filesystem::temp_directory_path() /
                      ("posewatch-bench-live-" + std::to_string(::getpid()) + (tls ? "-tls" : ""));
    std::shared_ptr<asio::ssl::context> server_tls, client_tls;
    if (tls) {
      // A CA and certificate of the benchmark's own; clients verify against the CA.
      const std::string certs = (work / "certs").string();
      if (std::system((std::string(POSEWATCH_SOURCE_DIR) + "/scripts/make-certs.sh " + certs +
                       " > /dev/null")
                          .c_str()) != 0) {
        return std::fprintf(stderr, "make-certs.sh failed\n"), 1;
      }
      pw::Result<std::shared_ptr<asio::ssl::context>> s =
          pw::ServerTlsContext(certs + "/server.pem", certs + "/server.key");
      pw::Result<std::shared_ptr<asio::ssl::context>> c =
          pw::ClientTlsContext({certs + "/ca.pem", "", false}, {"127.0.0.1", "0"});
      if (!s || !c) return std::fprintf(stderr, "TLS set-up failed\n"), 1;
      server_tls = *s;
      client_tls = *c;
    }
    pw::ServerOptions so;
    so.listen = {"127.0.0.1", "0"};
    so.tls = server_tls;
    so.session.data_dir = work / "data";
    so.session.reconstructor.method = *m;
    asio::io_context io;
    std::atomic<int> server_messages{0};
    pw::DatabaseSets dbs(db->db);
    pw::ReconstructionServer server(io, dbs, credentials, so,
                                    [&](const std::string&) { ++server_messages; });
    if (pw::Status s = server.Start(); !s)
      return std::fprintf(stderr, "%s\n", s.error().message.c_str()), 1;
    const std::string port = std::to_string(server.port());
    std::thread server_thread([&] { io.run(); });

    std::vector<std::unique_ptr<pw::ViewerLink>> links;
    for (int v = 0; v < viewers; ++v) {
      pw::LinkOptions lo{{{{"127.0.0.1", port}, client_tls}},
                         "p" + std::to_string(v % patients),
                         viewer_tokens[v]};
      links.push_back(std::make_unique<pw::ViewerLink>(lo, nullptr));
      links.back()->Start();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));

    std::vector<std::thread> nodes;
    std::vector<pw::CaptureResult> results(patients);
    std::atomic<int> failures{0};
    volatile std::sig_atomic_t never = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int p = 0; p < patients; ++p) {
      nodes.emplace_back([&, p] {
        pw::SimulationOptions sim;
        sim.take = take;
        sim.skeleton_dir = POSEWATCH_SKELETON_DIR;
        pw::Result<std::unique_ptr<pw::SampleSource>> src = pw::CreateSimulatedSource(sim);
        pw::Result<std::unique_ptr<pw::Spool>> spool =
            pw::Spool::Open(work / ("spool" + std::to_string(p)));
        if (!src || !spool) return void(++failures);
        pw::UplinkOptions uo;
        uo.servers = {{{"127.0.0.1", port}, client_tls}};
        uo.session = "p" + std::to_string(p);
        uo.token = capture_tokens[p];
        pw::Result<pw::CaptureResult> r = pw::RunCapture(
            src->get(), spool->get(), nullptr, uo, [](const std::string&) {}, &never);
        if (!r || !r->finished) return void(++failures);
        results[p] = *r;
      });
    }
    for (auto& t : nodes) t.join();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));

    std::vector<double> latencies;
    uint64_t received = 0;
    for (auto& l : links) {
      const std::vector<double> lat = l->Latencies();
      latencies.insert(latencies.end(), lat.begin(), lat.end());
      received += l->Snapshot().poses;
      l->Stop();
    }
    uint64_t sent = 0, arrived = 0, refused = 0, duplicates = 0, poses = 0, dropped = 0;
    double worst_lag = 0;
    for (const auto& r : results) sent += r.produced;
    for (const auto& [id, c] : server.counters()) {
      arrived += c.samples;
      refused += c.refused;
      duplicates += c.duplicates;
      poses += c.poses;
      dropped += c.dropped_poses;
      worst_lag = std::max(worst_lag, c.worst_lag_s);
    }
    asio::post(io, [&] { server.Stop(); });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    io.stop();
    server_thread.join();
    std::error_code ec;
    std::filesystem::remove_all(work, ec);

    const double take_s = sent / 5.0 / 100.0 / std::max(patients, 1);
    std::printf(
        "%s: patients %d, viewers %d, method %s, take %.1f s, wall %.1f s (real time: %s)\n",
        tls ? "TLS" : "plaintext", patients, viewers, method.c_str(), take_s, wall,
        wall < take_s * 1.05 + 1 ? "yes" : "no");
    std::printf(
        "samples: sent %llu, arrived %llu, refused %llu, duplicates %llu, failed nodes %d\n",
        (unsigned long long)sent, (unsigned long long)arrived, (unsigned long long)refused,
        (unsigned long long)duplicates, failures.load());
    std::printf(
        "poses: made %llu, received by viewers %llu (expected %llu), dropped for slow viewers "
        "%llu\n",
        (unsigned long long)poses, (unsigned long long)received,
        (unsigned long long)(poses / std::max(patients, 1)) * viewers, (unsigned long long)dropped);
    std::printf(
        "latency sample -> viewer: p50 %.2f ms, p99 %.2f ms, max %.2f ms over %zu poses; worst "
        "reconstruction lag %.3f s\n",
        pw::Percentile(latencies, 0.5), pw::Percentile(latencies, 0.99),
        pw::Percentile(latencies, 1.0), latencies.size(), worst_lag);
    {
      nlohmann::ordered_json& j = report[tls ? "tls" : "plaintext"];
      j["patients"] = patients;
      j["viewers"] = viewers;
      j["method"] = method;
      j["take_s"] = take_s;
      j["wall_s"] = wall;
      j["samples_sent"] = sent;
      j["samples_arrived"] = arrived;
      j["refused"] = refused;
      j["poses"] = poses;
      j["poses_received"] = received;
      j["dropped"] = dropped;
      j["latency_p50_ms"] = pw::Percentile(latencies, 0.5);
      j["latency_p99_ms"] = pw::Percentile(latencies, 0.99);
      j["worst_lag_s"] = worst_lag;
    }
    return failures.load() == 0 && sent == arrived ? 0 : 1;
  };
  // With --compare-tls both run here, one after the other, on the same machine.
  int rc = run(false);
  if (compare_tls) rc |= run(true);
  if (!json_path.empty()) std::ofstream(json_path) << report.dump(2) << "\n";
  return rc;
}
