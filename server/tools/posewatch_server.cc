// posewatch-server: capture nodes and viewers on one TCP port, one live
// reconstruction session per patient, recordings in the data folder.
//
//   posewatch-server --listen 127.0.0.1:7420 --db DIR [--db DIR ...] --data DIR --tokens FILE

#include <fstream>
#include <iostream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "common/util/log_text.h"
#include "server/database/database_cache.h"
#include "server/net/reconstruction_server.h"

namespace pw = posewatch;

int main(int argc, char** argv) {
  CLI::App app{"posewatch-server: live whole-body reconstruction for capture nodes and viewers"};
  std::string listen = "127.0.0.1:7420", data = "posewatch-data", tokens_file, port_file;
  std::vector<std::string> db_dirs;
  std::string method = "ciolng", sensors = "5", features = "acc+ori", cache;
  std::string skeletons = POSEWATCH_SKELETON_DIR;
  app.add_option("--listen", listen,
                 "HOST:PORT to accept capture nodes and viewers on (port 0: any)")
      ->capture_default_str();
  app.add_option("--db", db_dirs, "Database takes (BVH files, recursively)")->required();
  app.add_option("--data", data, "Folder for session recordings")->capture_default_str();
  app.add_option("--tokens", tokens_file, "Sessions and their tokens: SESSION_ID TOKEN per line")
      ->required();
  app.add_option("--method", method, "mean-pose, knn, olng or ciolng")->capture_default_str();
  app.add_option("--sensors", sensors, "Sensor set the capture nodes wear")->capture_default_str();
  app.add_option("--features", features, "acc, acc+gyro or acc+ori")->capture_default_str();
  app.add_option("--cache", cache, "Database cache file ('-' for none)");
  app.add_option("--skeletons", skeletons, "Folder of skeleton mapping files")
      ->capture_default_str();
  app.add_option("--port-file", port_file, "Write the port listened on to this file");
  CLI11_PARSE(app, argc, argv);

  auto fail = [](const std::string& m) {
    spdlog::error("{}", m);
    return 1;
  };
  pw::Result<pw::HostPort> hp = pw::ParseHostPort(listen);
  if (!hp) return fail("--listen: " + hp.error().message);
  pw::Result<pw::AccessTokens> tokens = pw::AccessTokens::Load(tokens_file);
  if (!tokens) return fail(tokens.error().message);
  pw::Result<pw::Method> m = pw::ParseMethod(method);
  if (!m) return fail(m.error().message);
  pw::Result<pw::FeatureSet> fs = pw::ParseFeatureSet(features);
  if (!fs) return fail(fs.error().message);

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
  pw::ServerOptions options;
  options.session.history = history->get();
  options.listen = *hp;
  options.session.reconstructor.method = *m;
  options.session.data_dir = data;
  asio::io_context io;
  pw::ReconstructionServer server(
      io, opened->db, std::move(*tokens), options,
      [](const std::string& s) { spdlog::info("{}", pw::LogText(s, 4096)); });
  if (pw::Status s = server.Start(); !s) return fail(s.error().message);
  spdlog::info("listening on {}:{} (capture nodes and viewers), recordings in {}", hp->host,
               server.port(), data);
  if (!port_file.empty()) std::ofstream(port_file) << server.port() << "\n";

  asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](std::error_code, int sig) {
    spdlog::info("signal {}: writing the takes in progress and stopping", sig);
    server.Stop();
    // Let the last messages go out, then end.
    auto timer = std::make_shared<asio::steady_timer>(io, std::chrono::milliseconds(500));
    timer->async_wait([&io, timer](std::error_code) { io.stop(); });
  });
  io.run();
  for (const auto& [id, c] : server.counters()) {
    spdlog::info(
        "session {}: {} samples ({} duplicates, {} refused), {} frames, {} poses, {} dropped "
        "for slow viewers, worst lag {:.3f} s",
        id, c.samples, c.duplicates, c.refused, c.frames, c.poses, c.dropped_poses, c.worst_lag_s);
  }
  return 0;
}
