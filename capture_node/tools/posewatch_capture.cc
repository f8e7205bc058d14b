// posewatch-capture: reads the remotes (or a simulation, or a replay) and
// streams calibrated samples to the server, spooling them on disk until the
// server acknowledges them.
//
//   posewatch-capture --server HOST:PORT --session ID --token-file FILE --source SOURCE
//   SOURCE: wiimote | simulate:TAKE.bvh | replay:LOG | sisfall:PATH | hidlog:FILE
//   posewatch-capture --source hidlog:FILE --dump     decoded samples as JSON lines
//   posewatch-capture --source wiimote --check        guided check of the remotes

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
#include "capture_node/wiimote/remote_check.h"
#include "common/sensors/wiimote_constants.h"
#include "common/util/config_file.h"
#include "common/util/install_paths.h"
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
    for (int idle = 0;;) {
      Result<PollResult> r = driver.Poll(0, &s);
      if (!r) return Fail(r.error().message);
      if (*r == PollResult::kGone) break;
      if (*r == PollResult::kMotionPlusOff) {
        spdlog::info("{}: the MotionPlus stopped; switching it on again", file.string());
        if (Status st = driver.RestartMotionPlus(); !st) return Fail(st.error().message);
        continue;
      }
      // A script only times out where it waits for a write the driver does not make.
      if (*r == PollResult::kNothing && ++idle > 1000) {
        return Fail(file.string() + ":" + std::to_string(t->current_line()) +
                    ": the script waits for a write the driver does not make");
      }
      if (*r != PollResult::kSample) continue;
      idle = 0;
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

// --check: the guided check of each remote in turn, showing LEDS (or, for
// several, the number of each); exits 0 when all pass.
int Check(std::vector<std::unique_ptr<HidTransport>> transports, uint8_t leds) {
  const auto say = [](const std::string& line) { std::cout << "  " << line << std::endl; };
  size_t passed = 0;
  for (size_t i = 0; i < transports.size(); ++i) {
    std::cout << "remote " << i + 1 << " of " << transports.size() << std::endl;
    WiimoteDriver driver(transports[i].get(),
                         transports.size() == 1 ? leds : static_cast<uint8_t>(0x10 << (i % 4)));
    Result<bool> ok = CheckRemote(&driver, RemoteCheckOptions{}, say);
    if (!ok) say("could not be checked: " + ok.error().message);
    if (ok && *ok) ++passed;
  }
  std::cout << passed << " of " << transports.size() << " remotes passed" << std::endl;
  return passed == transports.size() ? 0 : 1;
}

struct FoundRemote {
  std::string serial;  // the Bluetooth address
  std::unique_ptr<HidTransport> transport;
};

// Every Wii Remote hidapi sees, opened.
Result<std::vector<FoundRemote>> OpenAllRemotes() {
  Result<std::vector<RemoteInfo>> found = FindRemotes();
  if (!found) return found.error();
  if (found->empty()) {
    return Error{
        "no Wii Remote found (pair it with `bluetoothctl`, press 1+2 or the red sync "
        "button; the hidraw backend must see it)"};
  }
  std::vector<FoundRemote> open;
  for (const RemoteInfo& info : *found) {
    Result<std::unique_ptr<HidTransport>> t = OpenHidapiTransport(info);
    if (!t) {
      spdlog::warn("{}; left out", t.error().message);
      continue;
    }
    open.push_back({info.serial, std::move(*t)});
  }
  if (open.empty()) return Error{"no Wii Remote could be opened"};
  return open;
}

// Roles of real remotes: a TOML file mapping Bluetooth addresses to sites,
// or, without one, the press-A step.
Result<std::vector<Remote>> OpenRealRemotes(const std::string& roles_file) {
  Result<std::vector<FoundRemote>> open = OpenAllRemotes();
  if (!open) return open.error();
  std::vector<Remote> remotes;
  std::vector<std::string> serials;
  for (FoundRemote& f : *open) {
    serials.push_back(f.serial);
    remotes.push_back({std::move(f.transport), SensorSite::kChest});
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
  // The press-A step, among the remotes that start (an empty DolphinBar slot does not).
  std::vector<Remote> started;
  std::vector<std::unique_ptr<WiimoteDriver>> drivers;
  std::vector<WiimoteDriver*> raw;
  for (Remote& r : remotes) {
    auto driver = std::make_unique<WiimoteDriver>(r.transport.get(), 0xF0);
    if (Status s = driver->Initialize(); !s) {
      spdlog::warn("{}; left out", s.error().message);
      continue;
    }
    raw.push_back(driver.get());
    drivers.push_back(std::move(driver));
    started.push_back(std::move(r));
  }
  if (started.empty()) return Error{"no Wii Remote started"};
  remotes = std::move(started);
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
  std::vector<std::string> servers = {"127.0.0.1:7420"};
  std::string session, token_file, source, spool_dir, record, roles_file;
  std::string skeleton_dir = DefaultSkeletonDir(), role = "left_wrist";
  bool fast = false, dump = false, check = false;
  double rest = 2.0;
  app.add_option("--server", servers,
                 "HOST:PORT of posewatch-server; several (a cluster's edges, docs/cluster.md) are "
                 "tried in turn")
      ->capture_default_str();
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
  app.add_option("--role", role, "hidlog: the body site of the scripted remote (its LEDs)")
      ->capture_default_str();
  app.add_option("--rest", rest, "wiimote/hidlog: seconds of T-pose at the start")
      ->capture_default_str();
  app.add_option("--skeletons", skeleton_dir, "skeleton mapping folder")->capture_default_str();
  app.add_flag("--dump", dump, "hidlog: print decoded samples as JSON lines and exit");
  app.add_flag("--check", check,
               "wiimote/hidlog: guided check of each remote (battery, MotionPlus, gyro signs) "
               "and exit; the first thing to run with real remotes");
  ConfigFile config(&app, "/etc/posewatch/capture.toml");
  if (const int rc = config.Parse(argc, argv); rc >= 0) return rc;

  const auto colon = source.find(':');
  const std::string kind = source.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : source.substr(colon + 1);
  Result<SensorSite> hidlog_site = ParseSiteName(role);
  if (!hidlog_site) return Fail("--role: " + hidlog_site.error().message);
  if (dump) {
    if (kind != "hidlog") return Fail("--dump needs --source hidlog:FILE");
    return Dump(arg, RoleLeds(*hidlog_site));
  }
  if (check) {
    std::vector<std::unique_ptr<HidTransport>> transports;
    if (kind == "hidlog") {
      Result<ScriptedTransport> t = ScriptedTransport::Load(arg);
      if (!t) return Fail(t.error().message);
      transports.push_back(std::make_unique<ScriptedTransport>(std::move(*t)));
    } else if (kind == "wiimote") {
      Result<std::vector<FoundRemote>> open = OpenAllRemotes();
      if (!open) return Fail(open.error().message);
      for (FoundRemote& f : *open) transports.push_back(std::move(f.transport));
    } else {
      return Fail("--check needs --source wiimote or hidlog:FILE");
    }
    return Check(std::move(transports), RoleLeds(*hidlog_site));
  }
  if (session.empty()) return Fail("--session is required (on the command line or in --config)");
  Result<std::string> token = ReadClientToken(token_file);
  if (!token) return Fail(token.error().message + config.Where("token-file"));
  Result<std::vector<ServerAddress>> to = ParseServers(servers, tls);
  if (!to) return Fail(to.error().message + config.Where("server"));
  if (config.check()) {
    std::printf("%s", config.Effective().c_str());
    return 0;
  }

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
  uo.servers = std::move(*to);
  uo.session = session;
  uo.token = *token;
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
