// An 8-bit RGBA image in memory and its PNG file form (libpng). Used by the renderer's
// screenshots and by the tests that check them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"

namespace deform::view {

/// Pixels row by row from the top-left corner, 4 bytes (R, G, B, A) per pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes

  const std::uint8_t* pixel(int x, int y) const {
    return rgba.data() + 4 * (static_cast<std::size_t>(y) * width + x);
  }
};

/// Writes `image` as an 8-bit RGB PNG (alpha dropped: screenshots are opaque, and RGB files
/// are smaller). Errors: InvalidArgument (empty image or wrong buffer size), Internal (I/O or
/// libpng failure, naming the path).
Status write_png(const Image& image, const std::string& path);
/// Reads a PNG of any bit depth and colour type as 8-bit RGBA. Errors: NotFound, InvalidArgument
/// (not a PNG, or corrupt).
Result<Image> read_png(const std::string& path);

}  // namespace deform::view
