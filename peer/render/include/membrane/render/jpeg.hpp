#pragma once
// JPEG for frames, on libturbojpeg (Debian's libturbojpeg0): one encoder or decoder handle made
// once and reused, since making one costs more than encoding a small frame.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace membrane::render {

/// Pixels in memory: 4 bytes per pixel (R, G, B, A; A ignored), rows `strideBytes` apart.
struct RgbaImage {
  std::span<const std::uint8_t> bytes;
  int width = 0;
  int height = 0;
  std::size_t strideBytes = 0;  // >= 4 * width
  bool bottomUp = false;        // the first row in memory is the picture's bottom row (GL's order)
};

class JpegEncoder {
 public:
  /// runtime_error when libturbojpeg cannot make a handle.
  JpegEncoder();
  ~JpegEncoder();
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;

  /// quality 1..100, 4:2:0 chroma; invalid_argument for a bad quality or an image whose bytes do
  /// not hold width x height at its stride; runtime_error when libturbojpeg fails.
  std::vector<std::byte> encode(const RgbaImage& image, int quality);

 private:
  void* handle_ = nullptr;
};

/// A decoded JPEG, top row first, 3 bytes (R, G, B) per pixel.
struct RgbPicture {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

/// runtime_error naming the fault for bytes that are not a JPEG libturbojpeg reads.
RgbPicture decodeJpeg(std::span<const std::byte> jpeg);

/// Peak signal-to-noise ratio of two pictures of one size over R, G and B, in dB (8-bit peak
/// 255); +infinity when they are equal. invalid_argument for pictures of different sizes.
double psnr(const RgbPicture& a, const RgbPicture& b);

/// The RGB of an RGBA image, top row first.
RgbPicture toRgb(const RgbaImage& image);

}  // namespace membrane::render
