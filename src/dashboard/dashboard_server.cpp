#include "dashboard/dashboard_server.hpp"

#include <httplib.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "transport/text_checks.hpp"

namespace csc::dashboard {

const std::string& asset_dashboard_html();  // generated: cmake/embed_assets.cmake
const std::string& asset_plots_js();
const std::string& asset_dashboard_js();

const std::string& dashboard_page() { return asset_dashboard_html(); }
const std::string& plots_script() { return asset_plots_js(); }

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw std::runtime_error("dashboard: cannot read Chart.js at " + path +
                             " (Debian package libjs-chart.js; scripts/setup installs it)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool loopback(const std::string& address) { return address.rfind("127.", 0) == 0; }

}  // namespace

DashboardServer::DashboardServer(const LiveView& view, DashboardOptions options, EStopAction estop)
    : view_(view),
      options_(std::move(options)),
      estop_(std::move(estop)),
      chartjs_(read_file(options_.chartjs_path.empty() ? chartjs_path() : options_.chartjs_path)),
      server_(std::make_unique<httplib::Server>()) {
  routes();
  server_->set_keep_alive_max_count(1000);
  // SO_REUSEADDR only: cpp-httplib's default adds SO_REUSEPORT, with which a second dashboard
  // (another trial's launcher) would bind the same port and share its connections.
  server_->set_socket_options([](int s) {
    int yes = 1;
    setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  if (options_.port == 0) {
    port_ = server_->bind_to_any_port(options_.address);
  } else if (server_->bind_to_port(options_.address, options_.port)) {
    port_ = options_.port;
  } else {
    port_ = -1;
  }
  if (port_ <= 0)
    throw std::runtime_error("dashboard: cannot listen on " + options_.address + ":" + std::to_string(options_.port) +
                             " (port in use, or not an address of this machine): choose another with --dashboard PORT "
                             "or dashboard.port");
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  // Until it runs, Server::stop() would not close the socket and the join would wait forever.
  for (int i = 0; i < 2000 && !server_->is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

DashboardServer::~DashboardServer() { stop(); }

void DashboardServer::stop() {
  running_.store(false);
  // Each open stream ends with an `end` event and its last chunk (a page can tell the end of
  // the trial from a lost connection); bounded: a stuck client does not hold the launcher.
  for (int i = 0; i < 100 && viewers_.load() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (server_) server_->stop();
  if (thread_.joinable()) thread_.join();
}

std::string DashboardServer::url() const { return "http://" + options_.address + ":" + std::to_string(port_) + "/"; }

// A page served on a loopback address answers only to loopback names: another site the
// researcher's browser opens cannot rebind its own name to 127.0.0.1 and read the trial.
bool DashboardServer::host_allowed(const std::string& host) const {
  if (!loopback(options_.address)) return true;
  const std::string p = ":" + std::to_string(port_);
  return host == options_.address + p || host == "localhost" + p || host == "127.0.0.1" + p;
}

void DashboardServer::routes() {
  auto guarded = [this](auto handler) {
    return [this, handler](const httplib::Request& req, httplib::Response& res) {
      if (!host_allowed(req.get_header_value("Host"))) {
        res.status = 403;
        res.set_content("unexpected Host header\n", "text/plain");
        return;
      }
      res.set_header("Cache-Control", "no-store");
      res.set_header("X-Content-Type-Options", "nosniff");
      handler(req, res);
    };
  };
  server_->Get("/", guarded([](const httplib::Request&, httplib::Response& res) {
                 res.set_header("Content-Security-Policy",
                                "default-src 'self'; style-src 'self' 'unsafe-inline'; connect-src 'self'");
                 res.set_content(dashboard_page(), "text/html; charset=utf-8");
               }));
  server_->Get("/favicon.svg", guarded([](const httplib::Request&, httplib::Response& res) {
                 res.set_content("<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 16 16'><circle cx='8' cy='8' "
                                 "r='7' fill='#2e7d32'/></svg>",
                                 "image/svg+xml");
               }));
  server_->Get("/plots.js", guarded([](const httplib::Request&, httplib::Response& res) {
                 res.set_content(plots_script(), "text/javascript");
               }));
  server_->Get("/dashboard.js", guarded([](const httplib::Request&, httplib::Response& res) {
                 res.set_content(asset_dashboard_js(), "text/javascript");
               }));
  server_->Get("/chart.js", guarded([this](const httplib::Request&, httplib::Response& res) {
                 res.set_content(chartjs_, "text/javascript");
               }));
  server_->Get("/api/trial", guarded([this](const httplib::Request&, httplib::Response& res) {
                 nlohmann::json j = view_.describe();
                 j["trial"] = options_.trial;
                 res.set_content(j.dump(), "application/json");
               }));
  server_->Get("/api/events", guarded([this](const httplib::Request&, httplib::Response& res) {
                 auto cursor = std::make_shared<LiveView::Cursor>();
                 ++viewers_;
                 res.set_chunked_content_provider(
                     "text/event-stream",
                     [this, cursor](std::size_t, httplib::DataSink& sink) {
                       const bool last = !running_.load();
                       std::string e = "data: " + view_.delta(*cursor).dump() + "\n\n";
                       if (last) e += "event: end\ndata: {}\n\n";
                       if (!sink.write(e.data(), e.size())) return false;
                       if (last) {
                         sink.done();
                         return true;
                       }
                       std::this_thread::sleep_for(std::chrono::duration<double>(options_.event_period_s));
                       return true;
                     },
                     [this](bool) { --viewers_; });
               }));
  // The e-stop: a POST with a header a page of another origin cannot send without a CORS
  // preflight (never answered here), so no other site can stop the trial from the browser.
  server_->Post("/api/estop", guarded([this](const httplib::Request& req, httplib::Response& res) {
                  if (req.get_header_value("X-CSC-EStop") != "confirm") {
                    res.status = 400;
                    res.set_content("the e-stop needs the header X-CSC-EStop: confirm\n", "text/plain");
                    return;
                  }
                  const std::string by = transport::sanitize_text(req.remote_addr, 64);
                  res.set_content(nlohmann::json{{"result", estop_("dashboard at " + by)}}.dump(), "application/json");
                }));
}

}  // namespace csc::dashboard
