#include "membrane/protocol/frame.hpp"

#include <cstring>
#include <limits>
#include <stdexcept>

#include "membrane/protocol/json_fields.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::protocol {

namespace jf = json_fields;
using nlohmann::json;

namespace {

constexpr char kFrameMagic[4] = {'M', 'F', 'R', '1'};

double readInRange(const json& value, const std::string& path, double lo, double hi) {
  const double d = jf::readNumber(value, path);
  if (d < lo || d > hi) {
    jf::fieldError(path, "must be a number from " + jf::formatNumber(lo) + " to " + jf::formatNumber(hi) + ", got " +
                             jf::describe(value));
  }
  return d;
}

std::uint64_t readCount(const json& value, const std::string& path) {
  if (!value.is_number_unsigned() && !(value.is_number_integer() && value.get<std::int64_t>() >= 0)) {
    jf::fieldError(path, "must be an integer >= 0, got " + jf::describe(value));
  }
  return value.get<std::uint64_t>();
}

}  // namespace

json toJson(const Camera& c) {
  return json{{"azimuth", c.azimuth}, {"elevation", c.elevation}, {"distance", c.distance}, {"fov_deg", c.fovDegrees}};
}

json toJson(const View& v) {
  return json{{"width", v.width}, {"height", v.height}, {"quality", v.quality}, {"tint", v.tint}, {"camera", toJson(v.camera)}};
}

Camera cameraFromJson(const json& value, std::string_view where) {
  jf::ObjectReader object(value, std::string(where));
  Camera c;
  if (const json* v = object.optional("azimuth")) c.azimuth = jf::readNumber(*v, object.pathOf("azimuth"));
  if (const json* v = object.optional("elevation")) {
    c.elevation = readInRange(*v, object.pathOf("elevation"), -kMaxElevation, kMaxElevation);
  }
  if (const json* v = object.optional("distance")) {
    c.distance = readInRange(*v, object.pathOf("distance"), kMinCameraDistance, kMaxCameraDistance);
  }
  if (const json* v = object.optional("fov_deg")) {
    c.fovDegrees = readInRange(*v, object.pathOf("fov_deg"), kMinFieldOfView, kMaxFieldOfView);
  }
  object.finish();
  return c;
}

View viewFromJson(const json& value, std::string_view where) {
  jf::ObjectReader object(value, std::string(where));
  View v;
  if (const json* w = object.optional("width")) v.width = int(jf::readInteger(*w, object.pathOf("width"), kMinFrameSide, kMaxFrameWidth));
  if (const json* h = object.optional("height")) {
    v.height = int(jf::readInteger(*h, object.pathOf("height"), kMinFrameSide, kMaxFrameHeight));
  }
  if (const json* q = object.optional("quality")) {
    v.quality = int(jf::readInteger(*q, object.pathOf("quality"), kMinJpegQuality, kMaxJpegQuality));
  }
  if (const json* t = object.optional("tint")) v.tint = jf::readBoolean(*t, object.pathOf("tint"));
  if (const json* c = object.optional("camera")) v.camera = cameraFromJson(*c, object.pathOf("camera"));
  object.finish();
  return v;
}

json toJson(const FrameMeta& m) {
  return json{{"view", m.view},
              {"frame", m.frame},
              {"step", m.step},
              {"time", m.time},
              {"partition_version", m.partitionVersion},
              {"level_drawn", m.levelDrawn},
              {"triangles", m.triangles},
              {"pokes", m.pokes},
              {"render_ms", m.renderMs},
              {"spec", toJson(m.viewSpec)}};
}

FrameMeta frameMetaFromJson(const json& value, std::string_view where) {
  jf::ObjectReader object(value, std::string(where));
  FrameMeta m;
  m.view = readCount(object.required("view"), object.pathOf("view"));
  m.frame = readCount(object.required("frame"), object.pathOf("frame"));
  m.step = readCount(object.required("step"), object.pathOf("step"));
  m.time = jf::readNumber(object.required("time"), object.pathOf("time"));
  m.partitionVersion = readCount(object.required("partition_version"), object.pathOf("partition_version"));
  m.levelDrawn = int(jf::readInteger(object.required("level_drawn"), object.pathOf("level_drawn"), kMinLevel, kMaxLevel));
  m.triangles = readCount(object.required("triangles"), object.pathOf("triangles"));
  m.pokes = readCount(object.required("pokes"), object.pathOf("pokes"));
  m.renderMs = jf::readPositive(object.required("render_ms"), object.pathOf("render_ms"), false);
  m.viewSpec = viewFromJson(object.required("spec"), object.pathOf("spec"));
  object.finish();
  return m;
}

std::vector<std::byte> encodeFrame(const FrameMeta& meta, std::span<const std::byte> jpeg) {
  const std::string text = toJson(meta).dump();
  if (text.size() > kMaxFrameMetaBytes) {
    throw std::invalid_argument("a frame's metadata of " + std::to_string(text.size()) + " bytes is over the limit of " +
                                std::to_string(kMaxFrameMetaBytes));
  }
  const std::size_t total = 8 + text.size() + jpeg.size();
  if (total > kMaxFrameBytes) {
    throw std::invalid_argument("a frame of " + std::to_string(total) + " bytes is over the limit of " +
                                std::to_string(kMaxFrameBytes));
  }
  std::vector<std::byte> out(total);
  std::memcpy(out.data(), kFrameMagic, 4);
  const auto n = std::uint32_t(text.size());
  for (int i = 0; i < 4; ++i) out[4 + i] = std::byte((n >> (8 * i)) & 0xff);
  std::memcpy(out.data() + 8, text.data(), text.size());
  if (!jpeg.empty()) std::memcpy(out.data() + 8 + text.size(), jpeg.data(), jpeg.size());
  return out;
}

DecodedFrame decodeFrame(std::span<const std::byte> bytes) {
  DecodedFrame out;
  if (bytes.size() > kMaxFrameBytes) {
    out.error = "frame: " + std::to_string(bytes.size()) + " bytes is over the limit of " + std::to_string(kMaxFrameBytes);
    return out;
  }
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kFrameMagic, 4) != 0) {
    out.error = "frame: not a frame message (it starts with the 4 bytes \"MFR1\" and a length)";
    return out;
  }
  std::uint32_t n = 0;
  for (int i = 0; i < 4; ++i) n |= std::uint32_t(std::to_integer<unsigned>(bytes[4 + i])) << (8 * i);
  if (n > kMaxFrameMetaBytes || n > bytes.size() - 8) {
    out.error = "frame: a metadata length of " + std::to_string(n) + " bytes does not fit the message of " +
                std::to_string(bytes.size()) + " (at most " + std::to_string(kMaxFrameMetaBytes) + ")";
    return out;
  }
  const std::span<const std::byte> jpeg = bytes.subspan(8 + n);
  if (jpeg.size() < 4 || jpeg[0] != std::byte{0xff} || jpeg[1] != std::byte{0xd8}) {
    out.error = "frame: the picture after the metadata is not a JPEG (it starts FF D8)";
    return out;
  }
  try {
    const json meta = json::parse(reinterpret_cast<const char*>(bytes.data() + 8), reinterpret_cast<const char*>(bytes.data() + 8 + n));
    out.meta = frameMetaFromJson(meta);
    out.jpeg = jpeg;
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number past a double (found by fuzz_frame)
    out.error = std::string("frame: the metadata is not JSON: ") + e.what();
  } catch (const jf::FieldError& e) {
    out.error = e.what();
  }
  return out;
}

}  // namespace membrane::protocol
