// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/eval/plot.hpp>
#include <spherenet/types.hpp>
#include <spherenet/util/png.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

namespace spherenet::eval {

namespace {

// 5x7 glyphs, one byte per column, bit 0 = top row.
const std::map<char, std::array<std::uint8_t, 5>>& font() {
  static const std::map<char, std::array<std::uint8_t, 5>> f = {
      {'0', {0x3E, 0x51, 0x49, 0x45, 0x3E}}, {'1', {0x00, 0x42, 0x7F, 0x40, 0x00}},
      {'2', {0x42, 0x61, 0x51, 0x49, 0x46}}, {'3', {0x21, 0x41, 0x45, 0x4B, 0x31}},
      {'4', {0x18, 0x14, 0x12, 0x7F, 0x10}}, {'5', {0x27, 0x45, 0x45, 0x45, 0x39}},
      {'6', {0x3C, 0x4A, 0x49, 0x49, 0x30}}, {'7', {0x01, 0x71, 0x09, 0x05, 0x03}},
      {'8', {0x36, 0x49, 0x49, 0x49, 0x36}}, {'9', {0x06, 0x49, 0x49, 0x29, 0x1E}},
      {'A', {0x7E, 0x11, 0x11, 0x11, 0x7E}}, {'B', {0x7F, 0x49, 0x49, 0x49, 0x36}},
      {'C', {0x3E, 0x41, 0x41, 0x41, 0x22}}, {'D', {0x7F, 0x41, 0x41, 0x22, 0x1C}},
      {'E', {0x7F, 0x49, 0x49, 0x49, 0x41}}, {'F', {0x7F, 0x09, 0x09, 0x01, 0x01}},
      {'G', {0x3E, 0x41, 0x41, 0x51, 0x32}}, {'H', {0x7F, 0x08, 0x08, 0x08, 0x7F}},
      {'I', {0x00, 0x41, 0x7F, 0x41, 0x00}}, {'J', {0x20, 0x40, 0x41, 0x3F, 0x01}},
      {'K', {0x7F, 0x08, 0x14, 0x22, 0x41}}, {'L', {0x7F, 0x40, 0x40, 0x40, 0x40}},
      {'M', {0x7F, 0x02, 0x04, 0x02, 0x7F}}, {'N', {0x7F, 0x04, 0x08, 0x10, 0x7F}},
      {'O', {0x3E, 0x41, 0x41, 0x41, 0x3E}}, {'P', {0x7F, 0x09, 0x09, 0x09, 0x06}},
      {'Q', {0x3E, 0x41, 0x51, 0x21, 0x5E}}, {'R', {0x7F, 0x09, 0x19, 0x29, 0x46}},
      {'S', {0x46, 0x49, 0x49, 0x49, 0x31}}, {'T', {0x01, 0x01, 0x7F, 0x01, 0x01}},
      {'U', {0x3F, 0x40, 0x40, 0x40, 0x3F}}, {'V', {0x1F, 0x20, 0x40, 0x20, 0x1F}},
      {'W', {0x7F, 0x20, 0x18, 0x20, 0x7F}}, {'X', {0x63, 0x14, 0x08, 0x14, 0x63}},
      {'Y', {0x03, 0x04, 0x78, 0x04, 0x03}}, {'Z', {0x61, 0x51, 0x49, 0x45, 0x43}},
      {'.', {0x00, 0x60, 0x60, 0x00, 0x00}}, {'-', {0x08, 0x08, 0x08, 0x08, 0x08}},
      {':', {0x00, 0x36, 0x36, 0x00, 0x00}}, {'%', {0x23, 0x13, 0x08, 0x64, 0x62}},
      {'(', {0x00, 0x1C, 0x22, 0x41, 0x00}}, {')', {0x00, 0x41, 0x22, 0x1C, 0x00}},
      {'=', {0x14, 0x14, 0x14, 0x14, 0x14}}, {'/', {0x20, 0x10, 0x08, 0x04, 0x02}},
      {'_', {0x40, 0x40, 0x40, 0x40, 0x40}}, {'+', {0x08, 0x08, 0x3E, 0x08, 0x08}},
      {',', {0x00, 0x50, 0x30, 0x00, 0x00}}, {' ', {0x00, 0x00, 0x00, 0x00, 0x00}},
  };
  return f;
}

struct Rgb {
  std::uint8_t r, g, b;
};

void text(Image& img, int x, int y, const std::string& s, Rgb c, int scale = 1) {
  for (char ch : s) {
    auto it = font().find(char(std::toupper(static_cast<unsigned char>(ch))));
    if (it != font().end())
      for (int col = 0; col < 5; ++col)
        for (int row = 0; row < 7; ++row)
          if (it->second[col] >> row & 1)
            for (int dy = 0; dy < scale; ++dy)
              for (int dx = 0; dx < scale; ++dx) img.set(x + col * scale + dx, y + row * scale + dy, c.r, c.g, c.b);
    x += 6 * scale;
  }
}
int text_width(const std::string& s, int scale = 1) { return int(s.size()) * 6 * scale; }

void rect(Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) img.set(x, y, c.r, c.g, c.b);
}

void line(Image& img, int x0, int y0, int x1, int y1, Rgb c, int thick = 1) {
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int err = dx + dy;
  for (;;) {
    rect(img, x0 - thick / 2, y0 - thick / 2, x0 + (thick - 1) / 2, y0 + (thick - 1) / 2, c);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
}

std::string fmt(double v) {
  char buf[32];
  if (std::abs(v - std::round(v)) < 1e-9 && std::abs(v) < 1e7)
    std::snprintf(buf, sizeof(buf), "%.0f", v);
  else
    std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

const Rgb kPalette[] = {{31, 119, 180},  {214, 39, 40}, {44, 160, 44},   {255, 127, 14},
                        {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127}};

}  // namespace

void write_line_plot(const std::string& path, const std::vector<PlotSeries>& series, const PlotConfig& cfg) {
  double xmin = INFINITY, xmax = -INFINITY;
  std::vector<double> xticks;
  for (const auto& s : series)
    for (double x : s.x) {
      const double v = cfg.log_x ? std::log10(x) : x;
      if (!std::isfinite(v)) continue;
      xmin = std::min(xmin, v), xmax = std::max(xmax, v);
      if (std::find(xticks.begin(), xticks.end(), x) == xticks.end()) xticks.push_back(x);
    }
  if (!std::isfinite(xmin)) throw InputError("nothing to plot for " + path);
  if (xmax - xmin < 1e-12) xmin -= 0.5, xmax += 0.5;
  std::sort(xticks.begin(), xticks.end());

  Image img(cfg.width, cfg.height);
  const int left = 60, right = 190, top = 36, bottom = 50;
  const int pw = cfg.width - left - right, ph = cfg.height - top - bottom;
  auto px = [&](double x) {
    const double v = cfg.log_x ? std::log10(x) : x;
    return left + int(std::lround((v - xmin) / (xmax - xmin) * pw));
  };
  auto py = [&](double y) {
    const double t = (std::clamp(y, cfg.y_min, cfg.y_max) - cfg.y_min) / (cfg.y_max - cfg.y_min);
    return top + ph - int(std::lround(t * ph));
  };
  const Rgb black{0, 0, 0}, grid{225, 225, 225}, grey{90, 90, 90};
  for (int k = 0; k <= 5; ++k) {  // horizontal grid + y tick labels
    const double y = cfg.y_min + (cfg.y_max - cfg.y_min) * k / 5.0;
    line(img, left, py(y), left + pw, py(y), grid);
    const std::string lab = fmt(y * cfg.y_label_scale);
    text(img, left - 6 - text_width(lab), py(y) - 3, lab, grey);
  }
  // x ticks at the data positions (sweeps have few values); thinned out when they would overlap
  int last_x = -1000;
  for (double x : xticks) {
    line(img, px(x), top, px(x), top + ph, grid);
    const std::string lab = fmt(x);
    if (px(x) - text_width(lab) / 2 > last_x + 4) {
      text(img, px(x) - text_width(lab) / 2, top + ph + 6, lab, grey);
      last_x = px(x) + text_width(lab) / 2;
    }
  }
  line(img, left, top, left, top + ph, black);
  line(img, left, top + ph, left + pw, top + ph, black);
  text(img, left, 10, cfg.title, black, 2);
  text(img, left + pw / 2 - text_width(cfg.x_label) / 2, cfg.height - 20, cfg.x_label, black);
  text(img, 4, top - 14, cfg.y_label, black);

  for (std::size_t s = 0; s < series.size(); ++s) {
    const Rgb c = kPalette[s % (sizeof(kPalette) / sizeof(kPalette[0]))];
    int prev_x = 0, prev_y = 0;
    bool have_prev = false;
    for (std::size_t k = 0; k < series[s].x.size() && k < series[s].y.size(); ++k) {
      const double y = series[s].y[k];
      if (!std::isfinite(y)) {
        have_prev = false;
        continue;
      }
      const int X = px(series[s].x[k]), Y = py(y);
      if (have_prev) line(img, prev_x, prev_y, X, Y, c, 2);
      rect(img, X - 3, Y - 3, X + 3, Y + 3, c);
      prev_x = X, prev_y = Y, have_prev = true;
    }
    const int ly = top + 8 + int(s) * 16;
    rect(img, left + pw + 14, ly, left + pw + 26, ly + 8, c);
    text(img, left + pw + 32, ly + 1, series[s].name.substr(0, 25), black);
  }
  write_png(path, img);
}

}  // namespace spherenet::eval
