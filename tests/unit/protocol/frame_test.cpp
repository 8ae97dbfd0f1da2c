#include "membrane/protocol/frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "membrane/protocol/json_fields.hpp"

namespace membrane::protocol {
namespace {

using nlohmann::json;

std::vector<std::byte> someJpeg(std::size_t size = 64) {
  std::vector<std::byte> jpeg(size, std::byte{0x11});
  jpeg[0] = std::byte{0xff};
  jpeg[1] = std::byte{0xd8};
  return jpeg;
}

FrameMeta someMeta() {
  FrameMeta m;
  m.view = 3;
  m.frame = 17;
  m.step = 1234;
  m.time = 2.5;
  m.partitionVersion = 4;
  m.levelDrawn = 7;
  m.triangles = 65536;
  m.pokes = 2;
  m.renderMs = 12.5;
  m.viewSpec.width = 800;
  m.viewSpec.camera.azimuth = -1.25;
  return m;
}

std::string fieldOf(const json& j, bool view = true) {
  try {
    if (view) viewFromJson(j);
    else frameMetaFromJson(j);
  } catch (const json_fields::FieldError& e) {
    return e.path();
  }
  return "";
}

TEST(FrameView, DefaultsRoundTripAndLimitsNameTheField) {
  EXPECT_EQ(viewFromJson(json::object()), View{});
  View v;
  v.width = 1920;
  v.height = 1080;
  v.quality = 100;
  v.tint = true;
  v.camera = {7.5, -1.5, 50, 90};
  EXPECT_EQ(viewFromJson(toJson(v)), v);
  EXPECT_EQ(fieldOf({{"width", 1921}}), "view.width");
  EXPECT_EQ(fieldOf({{"height", 15}}), "view.height");
  EXPECT_EQ(fieldOf({{"width", 640.5}}), "view.width");
  EXPECT_EQ(fieldOf({{"quality", 0}}), "view.quality");
  EXPECT_EQ(fieldOf({{"tint", 1}}), "view.tint");
  EXPECT_EQ(fieldOf({{"camera", {{"distance", 0.5}}}}), "view.camera.distance");
  EXPECT_EQ(fieldOf({{"camera", {{"elevation", 2}}}}), "view.camera.elevation");
  EXPECT_EQ(fieldOf({{"camera", {{"fov_deg", 1}}}}), "view.camera.fov_deg");
  EXPECT_EQ(fieldOf({{"camera", {{"azimuth", "left"}}}}), "view.camera.azimuth");
  EXPECT_EQ(fieldOf({{"camera", {{"zoom", 2}}}}), "view.camera.zoom");
  EXPECT_EQ(fieldOf({{"colour", "red"}}), "view.colour");
  EXPECT_EQ(fieldOf(json::array()), "view");
  // JSON text has no NaN (and the parser refuses 1e400), but a json built in code may hold one.
  EXPECT_EQ(fieldOf({{"camera", {{"azimuth", std::nan("")}}}}), "view.camera.azimuth");
  EXPECT_EQ(fieldOf({{"camera", {{"distance", HUGE_VAL}}}}), "view.camera.distance");
}

TEST(FrameMessage, RoundTripsMetadataAndPicture) {
  const FrameMeta meta = someMeta();
  const auto jpeg = someJpeg(1000);
  const auto bytes = encodeFrame(meta, jpeg);
  const DecodedFrame decoded = decodeFrame(bytes);
  ASSERT_TRUE(decoded.meta) << decoded.error;
  EXPECT_EQ(decoded.meta->step, 1234u);
  EXPECT_EQ(decoded.meta->time, 2.5);
  EXPECT_EQ(decoded.meta->levelDrawn, 7);
  EXPECT_EQ(decoded.meta->viewSpec, meta.viewSpec);
  EXPECT_EQ(toJson(*decoded.meta), toJson(meta));
  ASSERT_EQ(decoded.jpeg.size(), jpeg.size());
  EXPECT_EQ(std::memcmp(decoded.jpeg.data(), jpeg.data(), jpeg.size()), 0);
}

TEST(FrameMessage, HostileBytesAreRefusedWithAReason) {
  const auto good = encodeFrame(someMeta(), someJpeg());
  const auto refused = [](std::vector<std::byte> bytes) {
    const DecodedFrame d = decodeFrame(bytes);
    EXPECT_FALSE(d.meta);
    EXPECT_FALSE(d.error.empty());
    return d.error;
  };
  EXPECT_NE(refused({}).find("not a frame"), std::string::npos);
  auto magic = good;
  magic[3] = std::byte{'2'};
  EXPECT_NE(refused(magic).find("not a frame"), std::string::npos);
  // Every truncation is refused, never read past the end.
  for (std::size_t n = 0; n < good.size() - 60; ++n) refused(std::vector<std::byte>(good.begin(), good.begin() + std::ptrdiff_t(n)));
  auto length = good;
  length[4] = length[5] = length[6] = length[7] = std::byte{0xff};
  EXPECT_NE(refused(length).find("metadata length"), std::string::npos);
  auto notJson = good;
  notJson[8] = std::byte{'!'};
  EXPECT_NE(refused(notJson).find("not JSON"), std::string::npos);
  auto notJpeg = good;
  notJpeg[notJpeg.size() - 64] = std::byte{0};
  EXPECT_NE(refused(notJpeg).find("not a JPEG"), std::string::npos);
  // Metadata with a bad field names it.
  json meta = toJson(someMeta());
  meta["level_drawn"] = 40;
  const std::string text = meta.dump();
  std::vector<std::byte> bytes(8 + text.size());
  std::memcpy(bytes.data(), "MFR1", 4);
  bytes[4] = std::byte(text.size() & 0xff);
  bytes[5] = std::byte(text.size() >> 8);
  std::memcpy(bytes.data() + 8, text.data(), text.size());
  const auto jpeg = someJpeg();
  bytes.insert(bytes.end(), jpeg.begin(), jpeg.end());
  EXPECT_NE(refused(bytes).find("frame.level_drawn"), std::string::npos);
  // A number past a double: nlohmann throws out_of_range there, not parse_error, and it escaped
  // decodeFrame (found by fuzz_frame: '10e640').
  const std::string overflow = R"({"view": 10e640})";
  std::vector<std::byte> big(8 + overflow.size());
  std::memcpy(big.data(), "MFR1", 4);
  big[4] = std::byte(overflow.size());
  std::memcpy(big.data() + 8, overflow.data(), overflow.size());
  big.insert(big.end(), jpeg.begin(), jpeg.end());
  EXPECT_NE(refused(big).find("not JSON"), std::string::npos);
  EXPECT_EQ(fieldOf({{"view", 1}}, false), "frame.frame");
  EXPECT_THROW(encodeFrame(someMeta(), std::vector<std::byte>(kMaxFrameBytes)), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::protocol
