// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Small line plots (PNG) for the benchmark sweeps: axes, grid, tick labels, a legend; text in a built-in
// 5x7 bitmap font (upper case, digits, a few symbols). Enough to look at a curve, not a plotting library.
#include <string>
#include <vector>

namespace spherenet::eval {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;  ///< same length; non-finite y values are skipped
};

struct PlotConfig {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width = 720;
  int height = 440;
  double y_min = 0.0, y_max = 1.0;
  double y_label_scale = 100.0;  ///< tick labels show y * scale (fractions as percent)
  bool log_x = false;
};

/// Writes the plot; throws InputError if the file cannot be written or there is nothing to plot.
void write_line_plot(const std::string& path, const std::vector<PlotSeries>& series, const PlotConfig& config);

}  // namespace spherenet::eval
