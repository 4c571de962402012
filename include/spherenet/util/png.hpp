// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// PNG output (8-bit RGB) for previews and plots; the encoder is stb_image_write.
#include <cstdint>
#include <string>
#include <vector>

namespace spherenet {

/// An RGB raster, row-major, origin at the top-left.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3 bytes

  Image() = default;
  Image(int w, int h, std::uint8_t r = 255, std::uint8_t g = 255, std::uint8_t b = 255);
  void set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b);  ///< ignores out-of-range pixels
};

/// Writes `image` as PNG; throws InputError if the file cannot be written.
void write_png(const std::string& path, const Image& image);

}  // namespace spherenet
