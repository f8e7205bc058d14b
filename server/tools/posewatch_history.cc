// posewatch-history: what the server remembers about a patient.
//
//   posewatch-history --data DIR recordings PATIENT
//   posewatch-history --data DIR days PATIENT
//   posewatch-history --data DIR alerts PATIENT [--open]
//   posewatch-history --data DIR export PATIENT --out DIR   timeline.csv, alerts.csv
//
// The motion itself is exported already: each recording's poses.bvh.

#include <cstdio>
#include <ctime>

#include <CLI/CLI.hpp>

#include "common/util/file_io.h"
#include "common/util/utc_time.h"
#include "server/history/history_store.h"

namespace pw = posewatch;

namespace {

std::string Utc(int64_t us) {
  if (us <= 0) return "-";
  return pw::FormatUtc(static_cast<std::time_t>(us / 1000000), "%Y-%m-%d %H:%M:%SZ");
}

int Fail(const std::string& m) {
  std::fprintf(stderr, "posewatch-history: %s\n", m.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posewatch-history: a patient's recordings, days, alerts and exports"};
  std::string data = "posewatch-data", patient, out;
  bool open_only = false;
  app.add_option("--data", data, "The server's data folder")->capture_default_str();
  app.require_subcommand(1);
  CLI::App* recordings = app.add_subcommand("recordings", "recorded takes");
  CLI::App* days = app.add_subcommand("days", "daily summaries");
  CLI::App* alerts = app.add_subcommand("alerts", "alerts and their acknowledgements");
  CLI::App* exporter = app.add_subcommand("export", "timeline and alerts as CSV");
  for (CLI::App* c : {recordings, days, alerts, exporter}) {
    c->add_option("patient", patient, "patient (session) id")->required();
  }
  alerts->add_flag("--open", open_only, "only open and acknowledged ones");
  exporter->add_option("--out", out, "folder for timeline.csv and alerts.csv")->required();
  CLI11_PARSE(app, argc, argv);

  if (!std::filesystem::exists(std::filesystem::path(data) / "history.sqlite")) {
    return Fail(data + ": no history.sqlite (not a posewatch-server data folder)");
  }
  // Read-only: safe while the server records, and it changes no row.
  pw::Result<std::unique_ptr<pw::HistoryStore>> h =
      pw::HistoryStore::Open(data, pw::HistoryStore::Access::kRead);
  if (!h) return Fail(h.error().message);
  if (recordings->parsed()) {
    pw::Result<std::vector<pw::RecordingRow>> rows = (*h)->Recordings(patient);
    if (!rows) return Fail(rows.error().message);
    std::printf("%-5s %-21s %-21s %-12s %8s %7s  %s\n", "id", "started", "ended", "state",
                "samples", "poses", "folder");
    for (const auto& r : *rows) {
      std::printf("%-5lld %-21s %-21s %-12s %8lld %7lld  %s\n", (long long)r.id,
                  Utc(r.started_us).c_str(), Utc(r.ended_us).c_str(), r.state.c_str(),
                  (long long)r.samples, (long long)r.poses, r.folder.c_str());
    }
  } else if (days->parsed()) {
    pw::Result<std::vector<pw::DailySummary>> rows = (*h)->Days(patient);
    if (!rows) return Fail(rows.error().message);
    for (const auto& d : *rows) {
      std::printf("%s: walking %.0f s, %d steps, %d sit-to-stand, %d alerts;", d.day.c_str(),
                  d.activity.walking_seconds, d.activity.steps, d.activity.sit_to_stand, d.alerts);
      for (const auto& [label, s] : d.activity.seconds) std::printf(" %s %.0f s", label.c_str(), s);
      if (!d.posture_seconds.empty()) std::printf("; posture:");
      for (const auto& [posture, s] : d.posture_seconds) {
        std::printf(" %s %.0f s", posture.c_str(), s);
      }
      std::printf("\n");
    }
  } else if (alerts->parsed()) {
    pw::Result<std::vector<pw::AlertRow>> rows = (*h)->Alerts(patient, open_only);
    if (!rows) return Fail(rows.error().message);
    for (const auto& a : *rows) {
      std::printf("#%lld %s %s %s at %.1f s (%s): %s%s\n", (long long)a.id, a.event.kind.c_str(),
                  std::string(pw::SeverityName(a.event.severity)).c_str(), a.state.c_str(),
                  a.event.time, Utc(a.raised_us).c_str(), a.event.message.c_str(),
                  a.acknowledged_by.empty() ? "" : (" [by " + a.acknowledged_by + "]").c_str());
    }
  } else {
    pw::Result<std::string> timeline = (*h)->TimelineCsv(patient);
    if (!timeline) return Fail(timeline.error().message);
    pw::Result<std::string> alert_csv = (*h)->AlertsCsv(patient);
    if (!alert_csv) return Fail(alert_csv.error().message);
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    for (const auto& [name, text] :
         {std::pair{"timeline.csv", *timeline}, {"alerts.csv", *alert_csv}}) {
      if (pw::Status s = pw::WriteFileAtomically(std::filesystem::path(out) / name, text); !s) {
        return Fail(s.error().message);
      }
      std::printf("%s/%s\n", out.c_str(), name);
    }
  }
  return 0;
}
