// csc-teleop — ITAE of a bilateral run (Eq 6.51 / 9.30).
#include "runtime/itae.hpp"

#include <cmath>
#include <stdexcept>

namespace csc::runtime {

namespace {

const std::vector<double>& column(const Recording& r, const std::string& name, const char* role) {
  const int c = r.column(name);
  if (c < 0) throw std::runtime_error(std::string(role) + " recording " + r.path + " has no column '" + name + "'");
  return r.data[static_cast<std::size_t>(c)];
}

// ∫_{a}^{b} t |e(t)| dt for e linear from ea (at a) to eb (at b), ea and eb not of opposite sign.
double piece(double a, double b, double ea, double eb) {
  const double m = 0.5 * (a + b), em = 0.5 * (ea + eb);
  return (b - a) / 6.0 * (a * std::abs(ea) + 4.0 * m * std::abs(em) + b * std::abs(eb));
}

}  // namespace

TrackingErrors tracking_errors(const Recording& master, const Recording& slave, const ErrorColumns& c) {
  const auto& tm = column(master, c.time, "master");
  const auto& xm = column(master, c.x_master, "master");
  const auto& fm = column(master, c.f_master, "master");
  const auto& ts = column(slave, c.time, "slave");
  const auto& xs = column(slave, c.x_slave, "slave");
  const auto& fe = column(slave, c.f_env, "slave");
  if (tm.empty() || ts.empty()) throw std::runtime_error("tracking errors: a recording has no samples");
  TrackingErrors out;
  out.t.reserve(tm.size());
  out.e_m.reserve(tm.size());
  out.e_f.reserve(tm.size());
  const bool same_grid = tm == ts;
  std::size_t j = 0;  // slave interval [ts[j], ts[j+1]] containing tm[i] (times increase)
  for (std::size_t i = 0; i < tm.size(); ++i) {
    double x_s = 0.0, f_e = 0.0;
    if (same_grid) {
      x_s = xs[i];
      f_e = fe[i];
    } else {
      const double t = tm[i];
      if (t < ts.front() || t > ts.back()) continue;
      while (j + 1 < ts.size() && ts[j + 1] < t) ++j;
      if (j + 1 >= ts.size() || ts[j + 1] == ts[j]) {
        x_s = xs[j];
        f_e = fe[j];
      } else {
        const double w = (t - ts[j]) / (ts[j + 1] - ts[j]);
        x_s = xs[j] + w * (xs[j + 1] - xs[j]);
        f_e = fe[j] + w * (fe[j + 1] - fe[j]);
      }
    }
    out.t.push_back(tm[i]);
    out.e_m.push_back(xm[i] - x_s);
    out.e_f.push_back(fm[i] - f_e);
  }
  return out;
}

double itae_integral(const std::vector<double>& t, const std::vector<double>& e) {
  if (t.size() != e.size()) throw std::invalid_argument("itae_integral: t and e differ in length");
  for (std::size_t i = 0; i < t.size(); ++i)
    if (!std::isfinite(t[i]) || !std::isfinite(e[i]))
      throw std::invalid_argument("itae_integral: non-finite sample at index " + std::to_string(i));
  double sum = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double a = t[i - 1], b = t[i], ea = e[i - 1], eb = e[i];
    if (b < a) throw std::invalid_argument("itae_integral: time decreases at index " + std::to_string(i));
    if (b == a) continue;
    if ((ea < 0.0 && eb > 0.0) || (ea > 0.0 && eb < 0.0)) {
      const double tc = a + (b - a) * ea / (ea - eb);  // the zero crossing of the interpolant
      sum += piece(a, tc, ea, 0.0) + piece(tc, b, 0.0, eb);
    } else {
      sum += piece(a, b, ea, eb);
    }
  }
  return sum;
}

ItaeParts itae_parts(const TrackingErrors& e) {
  return {itae_integral(e.t, e.e_m), itae_integral(e.t, e.e_f)};
}

double itae(const Recording& master, const Recording& slave, const ErrorColumns& columns) {
  return itae_parts(tracking_errors(master, slave, columns)).total();
}

}  // namespace csc::runtime
