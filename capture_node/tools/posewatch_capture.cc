// posewatch-capture: reads the remotes (or a simulation, or a replay) and
// streams calibrated samples to the server, spooling them on disk until the
// server acknowledges them.
//
//   posewatch-capture --server HOST:PORT --session ID --token-file FILE --source SOURCE
//   SOURCE: wiimote | simulate:TAKE.bvh | replay:LOG | sisfall:PATH | hidlog:FILE
//   posewatch-capture --source hidlog:FILE --dump     decoded samples as JSON lines

#include <csignal>
#include <cstdlib>
#include <iostream>

#include <spdlog/spdlog.h>
#include <toml++/toml.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "capture_node/hid/hidapi_transport.h"
#include "capture_node/hid/scripted_transport.h"
#include "capture_node/sources/replay_source.h"
#include "capture_node/sources/simulated_source.h"
#include "capture_node/sources/sisfall_source.h"
#include "capture_node/sources/wiimote_source.h"
#include "capture_node/uplink/capture_loop.h"
#include "common/sensors/wiimote_constants.h"
#include "proto/client_options.h"

namespace {

using namespace posewatch;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) {
  g_stop = 1;
}

int Fail(const std::string& message) {
  spdlog::error("{}", message);
  return 1;
}

// --dump: the driver's decoded samples, one JSON object per line.
int Dump(const std::filesystem::path& file, uint8_t leds) {
  Result<ScriptedTransport> t = ScriptedTransport::Load(file);
  if (!t) return Fail(t.error().message);
  WiimoteDriver driver(&*t, leds);
  for (;;) {
    if (Status s = driver.Initialize(); !s) return Fail(s.error().message);
    WiimoteSample s;
    for (;;) {
      Result<PollResult> r = driver.Poll(0, &s);
      if (!r) return Fail(r.error().message);
      if (*r == PollResult::kGone) break;
      if (*r != PollResult::kSample) continue;
      nlohmann::json j;
      j["t_ms"] = s.time_us / 1000.0;
      j["accel"] = {s.accel.x, s.accel.y, s.accel.z};
      if (s.gyro_valid) {
        j["gyro"] = {s.gyro.x, s.gyro.y, s.gyro.z};
        j["gyro_fast"] = {s.gyro_fast[0], s.gyro_fast[1], s.gyro_fast[2]};
      }
      j["buttons"] = s.buttons;
      j["battery"] = s.battery;
      j["battery_low"] = s.battery_low;
      std::cout << j.dump() << "\n";
    }
    Result<bool> back = t->Reopen();
    if (!back) return Fail(back.error().message);
    if (!*back) break;
    spdlog::info("{}: the remote is back", file.string());
  }
  return 0;
}

// Roles of real remotes: a TOML file mapping Bluetooth addresses to sites,
// or, without one, the press-A step.
Result<std::vector<Remote>> OpenRealRemotes(const std::string& roles_file) {
  Result<std::vector<RemoteInfo>> found = FindRemotes();
  if (!found) return found.error();
  if (found->empty()) {
    return Error{
        "no Wii Remote found (pair it with `bluetoothctl`, press 1+2 or the red sync "
        "button; the hidraw backend must see it)"};
  }
  std::vector<Remote> remotes;
  std::vector<std::string> serials;
  for (const RemoteInfo& info : *found) {
    if (const std::string advice = KernelDriverAdvice(info.path); !advice.empty()) {
      return Error{info.path + ": " + advice};
    }
    Result<std::unique_ptr<HidTransport>> t = OpenHidapiTransport(info);
    if (!t) return t.error();
    remotes.push_back({std::move(*t), SensorSite::kChest});
    serials.push_back(info.serial);
  }
  if (!roles_file.empty()) {
    toml::table table;
    try {
      table = toml::parse_file(roles_file);
    } catch (const toml::parse_error& e) {
      return Error{roles_file + ":" + std::to_string(e.source().begin.line) + ": " +
                   std::string(e.description())};
    }
    const toml::table* roles = table["remotes"].as_table();
    if (!roles) return Error{roles_file + ": no [remotes] table (address = \"site\")"};
    std::vector<Remote> assigned;
    for (size_t i = 0; i < remotes.size(); ++i) {
      const auto site_name = (*roles)[serials[i]].value<std::string>();
      if (!site_name) {
        spdlog::warn("remote {} is not in {}: left out", serials[i], roles_file);
        continue;
      }
      Result<SensorSite> site = ParseSiteName(*site_name);
      if (!site) return WithContext(roles_file, site.error());
      remotes[i].site = *site;
      assigned.push_back(std::move(remotes[i]));
    }
    return assigned;
  }
  std::vector<std::unique_ptr<WiimoteDriver>> drivers;
  std::vector<WiimoteDriver*> raw;
  for (Remote& r : remotes) {
    drivers.push_back(std::make_unique<WiimoteDriver>(r.transport.get(), 0xF0));
    if (Status s = drivers.back()->Initialize(); !s) return s.error();
    raw.push_back(drivers.back().get());
  }
  std::vector<SensorSite> wanted = {SensorSite::kLeftWrist, SensorSite::kRightWrist,
                                    SensorSite::kLeftAnkle, SensorSite::kRightAnkle,
                                    SensorSite::kChest};
  wanted.resize(std::min(wanted.size(), remotes.size()));
  Result<std::vector<SensorSite>> roles =
      AssignRolesByButton(raw, wanted, [](const std::string& s) { std::cout << s << std::endl; });
  if (!roles) return roles.error();
  for (size_t i = 0; i < remotes.size(); ++i) remotes[i].site = (*roles)[i];
  return remotes;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch capture node: Wii Remotes (or a simulation) to the server"};
  std::string server = "127.0.0.1:7420", session, token_file, source, spool_dir, record, roles_file;
  std::string skeleton_dir = POSEWATCH_SKELETON_DIR, role = "left_wrist";
  bool fast = false, dump = false;
  double rest = 2.0;
  app.add_option("--server", server, "HOST:PORT of posewatch-server")->capture_default_str();
  app.add_option("--session", session, "session (patient) id");
  ClientTlsOptions tls;
  AddClientOptions(app, &tls, &token_file);
  app.add_option("--source", source,
                 "wiimote | simulate:TAKE.bvh | replay:LOG | sisfall:PATH | hidlog:FILE")
      ->required();
  app.add_flag("--fast", fast, "simulate/replay/sisfall: as fast as the link takes it");
  app.add_option("--spool", spool_dir, "spool folder (default ~/.cache/posewatch/spool/SESSION)");
  app.add_option("--record", record, "also write every sample to this capture log");
  app.add_option("--roles", roles_file, "wiimote: TOML [remotes] address = \"site\"");
  app.add_option("--role", role, "hidlog: the body site of the scripted remote")
      ->capture_default_str();
  app.add_option("--rest", rest, "wiimote/hidlog: seconds of T-pose at the start")
      ->capture_default_str();
  app.add_option("--skeletons", skeleton_dir, "skeleton mapping folder")->capture_default_str();
  app.add_flag("--dump", dump, "hidlog: print decoded samples as JSON lines and exit");
  CLI11_PARSE(app, argc, argv);

  const auto colon = source.find(':');
  const std::string kind = source.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : source.substr(colon + 1);
  Result<SensorSite> hidlog_site = ParseSiteName(role);
  if (!hidlog_site) return Fail("--role: " + hidlog_site.error().message);
  if (dump) {
    if (kind != "hidlog") return Fail("--dump needs --source hidlog:FILE");
    return Dump(arg, RoleLeds(*hidlog_site));
  }
  if (session.empty()) return Fail("--session is required");
  Result<std::string> token = ReadClientToken(token_file);
  if (!token) return Fail(token.error().message);
  Result<HostPort> hp = ParseHostPort(server);
  if (!hp) return Fail("--server: " + hp.error().message);
  Result<std::shared_ptr<asio::ssl::context>> context = ClientTlsContext(tls, *hp);
  if (!context) return Fail(context.error().message);

  const auto log = [](const std::string& s) { spdlog::info("{}", s); };
  WiimoteSourceOptions wo;
  wo.body.rest_seconds = rest;
  Result<std::unique_ptr<SampleSource>> src =
      Error{"unknown source '" + kind + "' (wiimote, simulate:, replay:, sisfall:, hidlog:)"};
  if (kind == "simulate") {
    SimulationOptions so;
    so.take = arg;
    so.skeleton_dir = skeleton_dir;
    so.fast = fast;
    src = CreateSimulatedSource(so);
  } else if (kind == "replay") {
    src = CreateReplaySource(arg, fast);
  } else if (kind == "sisfall") {
    src = CreateSisfallSource(arg, wiimote::kReportRateHz, fast);
  } else if (kind == "hidlog") {
    Result<ScriptedTransport> t = ScriptedTransport::Load(arg);
    if (!t) return Fail(t.error().message);
    std::vector<Remote> remotes;
    remotes.push_back({std::make_unique<ScriptedTransport>(std::move(*t)), *hidlog_site});
    wo.script_times = true;
    src = CreateWiimoteSource(std::move(remotes), wo, log);
  } else if (kind == "wiimote") {
    Result<std::vector<Remote>> remotes = OpenRealRemotes(roles_file);
    if (!remotes) return Fail(remotes.error().message);
    src = CreateWiimoteSource(std::move(*remotes), wo, log);
  }
  if (!src) return Fail(src.error().message);

  if (spool_dir.empty()) {
    const char* cache = std::getenv("XDG_CACHE_HOME");
    const char* home = std::getenv("HOME");
    const std::filesystem::path base =
        cache ? cache : (home ? std::string(home) + "/.cache" : "/tmp");
    spool_dir = (base / "posewatch" / "spool" / session).string();
  }
  Result<std::unique_ptr<Spool>> spool = Spool::Open(spool_dir);
  if (!spool) return Fail(spool.error().message);
  SampleLogWriter recorder;
  if (!record.empty()) {
    if (Status s = recorder.Open(record, true); !s) return Fail(s.error().message);
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  UplinkOptions uo;
  uo.server = *hp;
  uo.session = session;
  uo.token = *token;
  uo.tls = *context;
  uo.sites = (*src)->Sites();
  Result<CaptureResult> run = RunCapture(src->get(), spool->get(), &recorder, uo, log, &g_stop);
  if (!run) return Fail(run.error().message);
  if (run->refused) return 2;
  if (!run->finished) {
    spdlog::info("stopped; {} samples left in the spool {}", run->left_in_spool, spool_dir);
    return 130;
  }
  const size_t produced = run->produced;
  spdlog::info("all {} samples acknowledged", produced);
  return 0;
}
