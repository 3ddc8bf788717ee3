// csc-launch's live dashboard: one page (and Chart.js, from Debian's libjs-chart.js on this
// machine: no internet needed) served by cpp-httplib, the trial's rows pushed as Server-Sent
// Events. Why cpp-httplib and SSE: the page only receives (one event stream) and sends one
// command (the e-stop, a POST); SSE is plain HTTP that the browser reconnects by itself, and
// cpp-httplib serves it with a chunked content provider — no WebSocket framing or asio event
// loop needed, and it is packaged by Debian (libcpp-httplib-dev).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "dashboard/live_view.hpp"
#include "dashboard/report_html.hpp"

namespace httplib {
class Server;
}

namespace csc::dashboard {

struct DashboardOptions {
  std::string address = "127.0.0.1";
  int port = 8080;                ///< 0: any free port (see DashboardServer::port)
  double event_period_s = 0.04;   ///< 25 events per second per page
  std::string chartjs_path;       ///< Chart.js to serve ("" : the path found at build time)
  nlohmann::json trial;           ///< id, architecture, fingerprint, ... shown in the page's header
};

/// What the page's e-stop button does (what csc-estop does); returns a line for the page.
using EStopAction = std::function<std::string(const std::string& reason)>;

/// Serves the page on its own threads from construction to destruction.
class DashboardServer {
 public:
  /// Binds and starts serving; throws std::runtime_error naming the address and port when it
  /// cannot bind (in use, not an address of this machine), or when Chart.js is missing.
  DashboardServer(const LiveView& view, DashboardOptions options, EStopAction estop);
  ~DashboardServer();
  DashboardServer(const DashboardServer&) = delete;
  DashboardServer& operator=(const DashboardServer&) = delete;

  int port() const noexcept { return port_; }
  /// "http://ADDRESS:PORT/"
  std::string url() const;
  /// Pages connected to the event stream now.
  int viewers() const noexcept { return viewers_.load(); }
  /// Stops serving (idempotent); open event streams end.
  void stop();

 private:
  void routes();
  bool host_allowed(const std::string& host_header) const;

  const LiveView& view_;
  DashboardOptions options_;
  EStopAction estop_;
  std::string chartjs_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<bool> running_{true};
  std::atomic<int> viewers_{0};
};

/// The page's files (compiled in).
const std::string& dashboard_page();
const std::string& plots_script();

}  // namespace csc::dashboard
