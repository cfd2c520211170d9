#include "report/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace robus::report {

namespace {

std::string fmt(double x, int decimals = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
  return buf;
}

std::string tick_label(double x, double step) {
  if (x == 0.0) return "0";
  const double a = std::abs(x);
  if (a >= 1e5 || a < 1e-3) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.0e", x);
    return buf;
  }
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  return fmt(x, std::min(decimals, 6));
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  bool empty() const { return !(lo <= hi); }
  void add(double x) {
    if (!std::isfinite(x)) return;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
};

}  // namespace

std::string escape_html(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int count) {
  std::vector<double> ticks;
  if (!(hi > lo) || count < 1) return {lo};
  const double raw = (hi - lo) / count;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  for (double x = std::ceil(lo / step - 1e-9) * step; x <= hi + 1e-9 * step; x += step)
    ticks.push_back(std::abs(x) < 1e-12 * step ? 0.0 : x);
  return ticks;
}

std::string render_svg(const Chart& c) {
  const double left = 64, right = 14, top = 26, bottom = 40;
  const double pw = c.width - left - right, ph = c.height - top - bottom;
  Range xr, yr;
  for (const auto& s : c.series)
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      if (!std::isfinite(s.v[i]) || (c.log_y && s.v[i] <= 0)) continue;
      xr.add(s.t[i]);
      yr.add(c.log_y ? std::log10(s.v[i]) : s.v[i]);
    }
  std::ostringstream o;
  o << "<svg class=\"chart\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " << c.width << ' ' << c.height
    << "\" role=\"img\" aria-label=\"" << escape_html(c.title) << "\">";
  o << "<text class=\"ct\" x=\"" << left << "\" y=\"16\">" << escape_html(c.title) << "</text>";
  if (xr.empty() || yr.empty()) {
    o << "<text class=\"cn\" x=\"" << left + pw / 2 << "\" y=\"" << top + ph / 2
      << "\" text-anchor=\"middle\">no samples</text></svg>";
    return o.str();
  }
  if (c.zero_line && !c.log_y) yr.add(0.0);
  if (std::isfinite(c.y_max) && !c.log_y && c.y_max > yr.lo) yr.hi = std::min(yr.hi, c.y_max);
  if (xr.hi - xr.lo < 1e-9) xr.hi = xr.lo + 1.0;
  if (yr.hi - yr.lo < 1e-12) {
    yr.lo -= 0.5;
    yr.hi += 0.5;
  }
  const double pad = 0.04 * (yr.hi - yr.lo);
  yr.lo -= pad;
  yr.hi += pad;
  auto X = [&](double t) { return left + (t - xr.lo) / (xr.hi - xr.lo) * pw; };
  auto Y = [&](double v) { return top + (yr.hi - v) / (yr.hi - yr.lo) * ph; };
  // Grid, ticks, axes.
  o << "<g class=\"grid\">";
  for (double t : nice_ticks(xr.lo, xr.hi, 10))
    o << "<line x1=\"" << fmt(X(t)) << "\" y1=\"" << top << "\" x2=\"" << fmt(X(t)) << "\" y2=\"" << top + ph
      << "\"/>";
  std::vector<double> yt;
  if (c.log_y) {
    for (double e = std::floor(yr.lo); e <= std::ceil(yr.hi); e += 1.0)
      if (e >= yr.lo && e <= yr.hi) yt.push_back(e);
  } else {
    yt = nice_ticks(yr.lo, yr.hi, 5);
  }
  for (double v : yt)
    o << "<line x1=\"" << left << "\" y1=\"" << fmt(Y(v)) << "\" x2=\"" << left + pw << "\" y2=\"" << fmt(Y(v))
      << "\"/>";
  o << "</g>";
  if (c.zero_line && !c.log_y)
    o << "<line class=\"zero\" x1=\"" << left << "\" y1=\"" << fmt(Y(0)) << "\" x2=\"" << left + pw << "\" y2=\""
      << fmt(Y(0)) << "\"/>";
  o << "<g class=\"tk\">";
  const auto xt = nice_ticks(xr.lo, xr.hi, 10);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1.0;
  for (double t : xt)
    o << "<text x=\"" << fmt(X(t)) << "\" y=\"" << top + ph + 15 << "\" text-anchor=\"middle\">"
      << tick_label(t, xstep) << "</text>";
  const double ystep = yt.size() > 1 ? yt[1] - yt[0] : 1.0;
  for (double v : yt)
    o << "<text x=\"" << left - 6 << "\" y=\"" << fmt(Y(v) + 4) << "\" text-anchor=\"end\">"
      << (c.log_y ? tick_label(std::pow(10.0, v), std::pow(10.0, v)) : tick_label(v, ystep)) << "</text>";
  o << "</g>";
  o << "<rect class=\"frame\" x=\"" << left << "\" y=\"" << top << "\" width=\"" << pw << "\" height=\"" << ph
    << "\"/>";
  o << "<text class=\"al\" x=\"" << left + pw / 2 << "\" y=\"" << c.height - 6 << "\" text-anchor=\"middle\">"
    << escape_html(c.x_label) << "</text>";
  o << "<text class=\"al\" transform=\"translate(14," << top + ph / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << escape_html(c.y_label) << "</text>";
  // Series: one path each, M at every restart after a gap; clipped to the plot area.
  static int clip_count = 0;
  const std::string clip = "clip" + std::to_string(++clip_count);
  o << "<clipPath id=\"" << clip << "\"><rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << pw
    << "\" height=\"" << ph << "\"/></clipPath><g clip-path=\"url(#" << clip << ")\">";
  for (const auto& s : c.series) {
    o << "<path class=\"ln\" stroke=\"" << escape_html(s.color) << "\" d=\"";
    bool pen = false;
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      const double v = s.v[i];
      if (!std::isfinite(v) || (c.log_y && v <= 0)) {
        pen = false;
        continue;
      }
      o << (pen ? 'L' : 'M') << fmt(X(s.t[i])) << ',' << fmt(Y(c.log_y ? std::log10(v) : v));
      pen = true;
    }
    o << "\"/>";
  }
  o << "</g>";
  // Legend, top right.
  double lx = left + pw - 10;
  for (auto it = c.series.rbegin(); it != c.series.rend(); ++it) {
    const double w = 26 + 7.0 * static_cast<double>(it->label.size());
    lx -= w;
    o << "<g class=\"lg\"><line x1=\"" << fmt(lx) << "\" y1=\"12\" x2=\"" << fmt(lx + 16) << "\" y2=\"12\" stroke=\""
      << escape_html(it->color) << "\"/><text x=\"" << fmt(lx + 20) << "\" y=\"16\">" << escape_html(it->label)
      << "</text></g>";
  }
  o << "</svg>";
  return o.str();
}

}  // namespace robus::report
