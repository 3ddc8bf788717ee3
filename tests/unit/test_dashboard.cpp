// The dashboard's pieces without a browser: LiveView (fingerprints, windows, cursors, the
// state shown), the server over real HTTP (routes, the Host check, the e-stop's header, the
// event stream's end) and report.html's contents.
#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dashboard/dashboard_server.hpp"
#include "dashboard/live_view.hpp"
#include "dashboard/report_html.hpp"
#include "runtime/clock.hpp"
#include "runtime/node_runtime.hpp"
#include "runtime/offline_sim.hpp"
#include "runtime/recording.hpp"
#include "runtime/trial.hpp"

namespace {

using csc::dashboard::LiveView;
using csc::transport::MonitorUpdate;

constexpr std::uint64_t kFp = 0xabcdef;

LiveView two_nodes(double window_s = 1.0) {
  return LiveView({{"master", "master", "", {"t_s", "safety_gain", "x_m1"}},
                   {"operator", "operator", "", {"t_s", "safety_gain", "x_op", "clutch"}}},
                  kFp, window_s);
}

MonitorUpdate row(const std::string& node, std::uint64_t seq, double t, std::vector<double> v,
                  csc::runtime::Fault f = csc::runtime::Fault::None) {
  MonitorUpdate u;
  u.node = node;
  u.fingerprint = kFp;
  u.seq = seq;
  u.trial_time_s = t;
  u.fault = static_cast<std::uint8_t>(f);
  u.values = std::move(v);
  return u;
}

TEST(LiveView, KeepsAWindowAndSendsEachRowOncePerReader) {
  LiveView v = two_nodes(1.0);
  const auto now = csc::runtime::monotonic_ns();
  for (std::uint64_t k = 0; k < 30; ++k) {
    const double t = 0.1 * static_cast<double>(k);
    v.on_monitor(row("master", k, t, {t, 1.0, 2 * t}), now);
  }
  LiveView::Cursor a, b;
  const auto first = v.delta(a);
  const auto& rows = first["nodes"]["master"]["rows"];
  // 1 s window behind t = 2.9: rows from t = 1.9 (floating point may keep 1.8's neighbour out).
  ASSERT_GE(rows.size(), 10u);
  ASSERT_LE(rows.size(), 11u);
  EXPECT_DOUBLE_EQ(rows.back()[0].get<double>(), 2.9);
  EXPECT_DOUBLE_EQ(rows.back()[2].get<double>(), 5.8);
  EXPECT_TRUE(v.delta(a)["nodes"]["master"]["rows"].empty()) << "a row is sent to a reader once";
  v.on_monitor(row("master", 30, 3.0, {3.0, 1.0, 6.0}), now);
  EXPECT_EQ(v.delta(a)["nodes"]["master"]["rows"].size(), 1u);
  EXPECT_GE(v.delta(b)["nodes"]["master"]["rows"].size(), 10u) << "each reader has its own cursor";
}

TEST(LiveView, DropsOtherTrialsUnknownNodesAndWrongWidths) {
  LiveView v = two_nodes();
  auto u = row("master", 0, 0, {0, 1, 0});
  u.fingerprint = kFp + 1;
  v.on_monitor(u, 0);
  v.on_monitor(row("intruder", 0, 0, {0, 1, 0}), 0);
  v.on_monitor(row("master", 0, 0, {0, 1}), 0);
  EXPECT_EQ(v.rejected(), 3u);
  LiveView::Cursor c;
  EXPECT_TRUE(v.delta(c)["nodes"]["master"]["rows"].empty());
  EXPECT_FALSE(v.delta(c)["nodes"].contains("intruder"));
}

TEST(LiveView, CountsGapsAndIgnoresDuplicates) {
  LiveView v = two_nodes(100);
  const auto now = csc::runtime::monotonic_ns();
  v.on_monitor(row("master", 1, 0.0, {0, 1, 0}), now);
  v.on_monitor(row("master", 1, 0.0, {0, 1, 0}), now);
  v.on_monitor(row("master", 5, 0.1, {0.1, 1, 0}), now);
  LiveView::Cursor c;
  const auto d = v.delta(c)["nodes"]["master"];
  EXPECT_EQ(d["rows"].size(), 2u);
  EXPECT_EQ(d["gaps"].get<int>(), 3);
  EXPECT_EQ(d["received"].get<int>(), 2);
}

TEST(LiveView, ShowsTheLoopsStateFromItsNewestRow) {
  LiveView v = two_nodes();
  LiveView::Cursor c;
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "not seen");
  csc::transport::NodeStatus s;
  s.node = "master";
  s.fingerprint = kFp;
  s.state = csc::transport::NodeState::Waiting;
  v.on_status(s, csc::runtime::monotonic_ns());
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "waiting");
  auto now = csc::runtime::monotonic_ns();
  v.on_monitor(row("master", 0, 0.0, {0, 0.5, 0}), now);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "engaging");
  v.on_monitor(row("master", 1, 0.1, {0.1, 1.0, 0}), now);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "engaged");
  v.on_monitor(row("master", 2, 0.2, {0.2, 0.0, 0}, csc::runtime::Fault::PeerLost), now);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "safe");
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["fault"], csc::runtime::to_string(csc::runtime::Fault::PeerLost));
  v.on_monitor(row("master", 3, 0.3, {0.3, 0.0, 0}, csc::runtime::Fault::Redesigning), now);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "re-design");
  v.on_monitor(row("master", 4, 0.4, {0.4, 0.0, 0}, csc::runtime::Fault::NonFiniteCommand), now);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "fault");
  v.on_monitor(row("operator", 0, 0.0, {0, 1.0, 0.1, 1.0}), now);
  EXPECT_EQ(v.delta(c)["nodes"]["operator"]["state"], "clutched");
  // Rows that stop arriving: the node shows silent, not its last state.
  v.on_monitor(row("operator", 1, 0.1, {0.1, 1.0, 0.1, 0.0}), now - 2 * LiveView::kSilentAfterNs);
  EXPECT_EQ(v.delta(c)["nodes"]["operator"]["state"], "silent");
}

// A node seen only through its status (another host's, its rows lost): its status state, and
// silent once the status stops too; a finished node stays finished.
TEST(LiveView, ANodeKnownFromItsStatusOnlyGoesSilentWhenTheStatusStops) {
  LiveView v = two_nodes();
  LiveView::Cursor c;
  csc::transport::NodeStatus s;
  s.node = "master";
  s.fingerprint = kFp;
  s.state = csc::transport::NodeState::Running;
  const auto now = csc::runtime::monotonic_ns();
  v.on_status(s, now);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "running");
  v.on_status(s, now - 2 * LiveView::kStatusSilentAfterNs);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "silent");
  s.state = csc::transport::NodeState::Done;
  v.on_status(s, now - 2 * LiveView::kStatusSilentAfterNs);
  EXPECT_EQ(v.delta(c)["nodes"]["master"]["state"], "done");
}

// ----- the server over real HTTP ------------------------------------------------------------

struct Served {
  LiveView view = two_nodes(10);
  std::atomic<int> estops{0};
  std::string reason;
  csc::dashboard::DashboardServer server{view, options(), [this](const std::string& r) {
                                           ++estops;
                                           reason = r;
                                           return std::string("sent");
                                         }};
  static csc::dashboard::DashboardOptions options() {
    csc::dashboard::DashboardOptions o;
    o.port = 0;
    o.event_period_s = 0.01;
    o.trial = {{"id", "unit"}};
    return o;
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", server.port());
    c.set_read_timeout(5, 0);
    return c;
  }
};

TEST(DashboardServer, ServesThePageChartJsAndTheTrial) {
  Served s;
  ASSERT_GT(s.server.port(), 0);
  auto c = s.client();
  auto page = c.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("/dashboard.js"), std::string::npos);
  EXPECT_NE(page->get_header_value("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  auto chart = c.Get("/chart.js");
  ASSERT_TRUE(chart);
  std::ifstream f(csc::dashboard::chartjs_path());
  std::stringstream want;
  want << f.rdbuf();
  EXPECT_EQ(chart->body, want.str()) << "Chart.js is Debian's file, served from this machine";
  auto trial = c.Get("/api/trial");
  ASSERT_TRUE(trial);
  const auto j = nlohmann::json::parse(trial->body);
  EXPECT_EQ(j["trial"]["id"], "unit");
  EXPECT_EQ(j["nodes"][0]["columns"][2], "x_m1");
  EXPECT_EQ(c.Get("/missing")->status, 404);
}

TEST(DashboardServer, AnswersOnlyToLoopbackNames) {
  Served s;
  auto c = s.client();
  auto r = c.Get("/api/trial", {{"Host", "attacker.example:80"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << "a DNS-rebound name must not read the trial";
  r = c.Get("/api/trial", {{"Host", "localhost:" + std::to_string(s.server.port())}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST(DashboardServer, TheEStopNeedsItsHeader) {
  Served s;
  auto c = s.client();
  auto r = c.Post("/api/estop", "", "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400) << "a plain cross-site form post must not stop the trial";
  EXPECT_EQ(s.estops.load(), 0);
  r = c.Post("/api/estop", {{"X-CSC-EStop", "confirm"}}, "", "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(s.estops.load(), 1);
  EXPECT_NE(s.reason.find("127.0.0.1"), std::string::npos);
}

TEST(DashboardServer, StreamsRowsAndEndsTheStreamOnStop) {
  Served s;
  const auto now = csc::runtime::monotonic_ns();
  s.view.on_monitor(row("master", 0, 0.0, {0.0, 1.0, 0.25}), now);
  std::string body;
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    s.server.stop();
  });
  auto c = s.client();
  auto r = c.Get("/api/events", [&](const char* data, std::size_t n) {
    body.append(data, n);
    return true;
  });
  stopper.join();
  ASSERT_TRUE(r) << "the stream must end cleanly (its last chunk), not be cut";
  EXPECT_NE(body.find("\"rows\":[[0.0,1.0,0.25]]"), std::string::npos) << body.substr(0, 300);
  EXPECT_NE(body.find("event: end"), std::string::npos);
  EXPECT_EQ(s.server.viewers(), 0);
}

TEST(DashboardServer, ABusyPortIsAClearError) {
  Served s;
  csc::dashboard::DashboardOptions o;
  o.port = s.server.port();
  try {
    csc::dashboard::DashboardServer again(s.view, o, [](const std::string&) { return std::string(); });
    FAIL() << "a second server bound the same port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(o.port)), std::string::npos) << e.what();
  }
}

// ----- report.html ----------------------------------------------------------------------------

std::string data_of(const std::string& html) {
  const std::string open = "<script id=\"csc-data\" type=\"application/json\">";
  const auto a = html.find(open);
  const auto b = html.find("</script>", a);
  return html.substr(a + open.size(), b - a - open.size());
}

TEST(ReportHtml, IsSelfContainedAndHoldsTheRecording) {
  const std::string dir = testing::TempDir() + "/report_unit";
  std::filesystem::remove_all(dir);
  auto trial = csc::runtime::load_trial(std::string(CSC_SOURCE_DIR) + "/config/ch6_delay.yaml",
                                        {"trial.duration_s=2"});
  csc::runtime::simulate(*trial, {dir, -1, 0});
  const std::string path = csc::dashboard::write_report_html(*trial, dir, "unit-test");
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string html = ss.str();
  // Offline: no src= or href= pointing anywhere, no fetch of another file.
  EXPECT_FALSE(std::regex_search(html, std::regex(R"((src|href)\s*=\s*["']?(https?:|//|/[a-z]))")));
  EXPECT_NE(html.find("Chart.js v"), std::string::npos) << "Chart.js inlined";
  const auto j = nlohmann::json::parse(data_of(html));
  EXPECT_EQ(j["tool"], "unit-test");
  EXPECT_EQ(j["trial"]["fingerprint"], csc::runtime::fingerprint_hex(trial->fingerprint));
  EXPECT_EQ(j["design"]["gains"].size(), trial->report.gains.size());
  EXPECT_EQ(j["design"]["gains"][0]["value"].get<double>(), trial->report.gains[0].value);
  const auto master = csc::runtime::read_recording(dir + "/master.csv");
  ASSERT_TRUE(j.at("recordings").contains("master")) << j.at("missing_recordings").dump();
  const auto& rec = j.at("recordings").at("master");
  EXPECT_EQ(rec["columns"].get<std::vector<std::string>>(), master.columns);
  EXPECT_EQ(rec["rows_recorded"].get<std::size_t>(), master.rows());
  const int x = master.column("x_m1");
  const std::size_t every = rec["every"];
  for (std::size_t k = 0; k < rec["rows"].size() - 1; ++k)
    EXPECT_EQ(rec.at("rows").at(k).at(static_cast<std::size_t>(x)).get<double>(),
              master.data[static_cast<std::size_t>(x)][k * every]);
  // Per-link delay histograms count every received sample of the recording.
  for (const auto& h : rec["delay_histograms"]) {
    std::uint64_t n = 0;
    for (const auto& b : h["bins"]) n += b[2].get<std::uint64_t>();
    EXPECT_EQ(n, h["samples"].get<std::uint64_t>());
  }
  EXPECT_EQ(rec["delay_histograms"].size(), 2u) << "master receives operator_force and slave_composite";
}

TEST(ReportHtml, HostileTextStaysText) {
  const std::string dir = testing::TempDir() + "/report_hostile";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string file = dir + "/hostile.yaml";
  {
    std::ifstream in(std::string(CSC_SOURCE_DIR) + "/config/ch6_nodelay.yaml");
    std::ofstream out(file);
    out << in.rdbuf() << "\n# </script><script>alert(1)</script> \"CSC_DATA\" /*CSC_PLOTS*/\n";
  }
  auto trial = csc::runtime::load_trial(file, {"trial.duration_s=0.05"});
  csc::runtime::simulate(*trial, {dir, -1, 0});
  std::ifstream f(csc::dashboard::write_report_html(*trial, dir, "unit-test"));
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string html = ss.str();
  EXPECT_EQ(html.find("<script>alert(1)"), std::string::npos) << "the trial's text cannot close the data element";
  const auto j = nlohmann::json::parse(data_of(html));
  EXPECT_NE(j["trial"]["text"].get<std::string>().find("</script><script>alert(1)</script>"), std::string::npos);
}

}  // namespace
