#include "membrane/render/jpeg.hpp"

#include <turbojpeg.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace membrane::render {

namespace {

void checkImage(const RgbaImage& image) {
  if (image.width < 1 || image.height < 1 || image.strideBytes < 4 * std::size_t(image.width) ||
      image.bytes.size() < image.strideBytes * std::size_t(image.height - 1) + 4 * std::size_t(image.width)) {
    throw std::invalid_argument("JPEG: an image of " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                                " pixels, rows " + std::to_string(image.strideBytes) + " bytes apart, does not fit its " +
                                std::to_string(image.bytes.size()) + " bytes");
  }
}

}  // namespace

JpegEncoder::JpegEncoder() : handle_(tjInitCompress()) {
  if (handle_ == nullptr) throw std::runtime_error(std::string("libturbojpeg: cannot make an encoder: ") + tjGetErrorStr());
}

JpegEncoder::~JpegEncoder() {
  if (handle_ != nullptr) tjDestroy(static_cast<tjhandle>(handle_));
}

std::vector<std::byte> JpegEncoder::encode(const RgbaImage& image, int quality) {
  if (quality < 1 || quality > 100) throw std::invalid_argument("JPEG quality must be 1..100, got " + std::to_string(quality));
  checkImage(image);
  unsigned char* out = nullptr;
  unsigned long size = 0;
  const int flags = TJFLAG_FASTDCT | (image.bottomUp ? TJFLAG_BOTTOMUP : 0);
  // tjCompress2 takes a non-const source pointer but only reads it.
  if (tjCompress2(static_cast<tjhandle>(handle_), const_cast<unsigned char*>(image.bytes.data()), image.width,
                  int(image.strideBytes), image.height, TJPF_RGBX, &out, &size, TJSAMP_420, quality, flags) != 0) {
    const std::string why = tjGetErrorStr2(static_cast<tjhandle>(handle_));
    tjFree(out);
    throw std::runtime_error("libturbojpeg: cannot encode a frame: " + why);
  }
  std::vector<std::byte> bytes(size);
  std::copy_n(reinterpret_cast<const std::byte*>(out), size, bytes.begin());
  tjFree(out);
  return bytes;
}

RgbPicture decodeJpeg(std::span<const std::byte> jpeg) {
  tjhandle handle = tjInitDecompress();
  if (handle == nullptr) throw std::runtime_error(std::string("libturbojpeg: cannot make a decoder: ") + tjGetErrorStr());
  RgbPicture out;
  int subsampling = 0, colourspace = 0;
  const auto* data = reinterpret_cast<const unsigned char*>(jpeg.data());
  if (tjDecompressHeader3(handle, data, static_cast<unsigned long>(jpeg.size()), &out.width, &out.height, &subsampling,
                          &colourspace) != 0) {
    const std::string why = tjGetErrorStr2(handle);
    tjDestroy(handle);
    throw std::runtime_error("not a JPEG: " + why);
  }
  out.rgb.resize(3 * std::size_t(out.width) * std::size_t(out.height));
  if (tjDecompress2(handle, data, static_cast<unsigned long>(jpeg.size()), out.rgb.data(), out.width, 3 * out.width,
                    out.height, TJPF_RGB, 0) != 0) {
    const std::string why = tjGetErrorStr2(handle);
    tjDestroy(handle);
    throw std::runtime_error("cannot decode the JPEG: " + why);
  }
  tjDestroy(handle);
  return out;
}

double psnr(const RgbPicture& a, const RgbPicture& b) {
  if (a.width != b.width || a.height != b.height || a.rgb.size() != b.rgb.size()) {
    throw std::invalid_argument("PSNR of pictures of different sizes");
  }
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = double(a.rgb[i]) - double(b.rgb[i]);
    sum += d * d;
  }
  if (sum == 0) return std::numeric_limits<double>::infinity();
  const double mse = sum / double(a.rgb.size());
  return 10 * std::log10(255.0 * 255.0 / mse);
}

RgbPicture toRgb(const RgbaImage& image) {
  checkImage(image);
  RgbPicture out{image.width, image.height, std::vector<std::uint8_t>(3 * std::size_t(image.width) * std::size_t(image.height))};
  for (int j = 0; j < image.height; ++j) {
    const int row = image.bottomUp ? image.height - 1 - j : j;
    const std::uint8_t* in = image.bytes.data() + std::size_t(row) * image.strideBytes;
    std::uint8_t* o = out.rgb.data() + 3 * std::size_t(j) * std::size_t(image.width);
    for (int i = 0; i < image.width; ++i) {
      o[3 * i] = in[4 * i];
      o[3 * i + 1] = in[4 * i + 1];
      o[3 * i + 2] = in[4 * i + 2];
    }
  }
  return out;
}

}  // namespace membrane::render
