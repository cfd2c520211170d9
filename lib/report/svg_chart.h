#pragma once
// Line charts as inline SVG: axes with round ticks, grid, a legend, one polyline per series
// (NaN breaks the line), linear or logarithmic y.
#include <cmath>
#include <string>
#include <vector>

namespace robus::report {

struct ChartSeries {
  std::string label;
  std::string color;  // CSS colour
  std::vector<double> t, v;  // already decimated
};

struct Chart {
  std::string title;
  std::string x_label = "time (s)";
  std::string y_label;
  bool log_y = false;
  bool zero_line = false;  // draw y = 0 (signed errors)
  double y_max = NAN;      // when finite: the top of the y axis; the lines are clipped there
  std::vector<ChartSeries> series;
  int width = 1100, height = 230;
};

// Round tick positions covering [lo, hi] (about `count` of them).
std::vector<double> nice_ticks(double lo, double hi, int count);

// The chart as an <svg> element (no external references).
std::string render_svg(const Chart& chart);

// Text escaped for HTML and SVG content and attributes.
std::string escape_html(const std::string& text);

}  // namespace robus::report
