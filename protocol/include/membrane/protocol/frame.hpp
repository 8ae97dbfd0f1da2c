#pragma once
// Frames for observers (DESIGN.md, "Frames"; server/api/openapi.yaml): what an observer asks to
// see (a View: picture size, JPEG quality, an orbit camera, the partition tint), the metadata a
// rendered frame carries, and the binary message a frame travels in from the rendering peer
// through the coordinator to every browser observing it. Both programs and the web page use
// these; nothing here renders or opens a socket.
//
// Camera: an orbit around the surface's centre (its bounding box's centre). azimuth about the
// vertical (y) axis and elevation above the horizontal plane, in radians; distance from the
// centre in units of the surface's bounding radius (so a camera means the same on every
// surface); fov_deg the vertical field of view. The eye looks at the centre, y up.
//
// JSON: {"width": 640, "height": 480, "quality": 80, "tint": false,
//        "camera": {"azimuth": 0.6, "elevation": 0.3, "distance": 3, "fov_deg": 40}}
// Every field optional (these defaults); unknown fields are refused.
//
// Frame message (one binary WebSocket message), little-endian:
//   offset 0  4 bytes  magic "MFR1" (version in the last byte)
//   offset 4  u32      n, the length of the metadata
//   offset 8  n bytes  metadata, UTF-8 JSON (FrameMeta)
//   offset 8+n         the JPEG, to the end of the message (starts FF D8)

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace membrane::protocol {

inline constexpr int kMinFrameSide = 16;
inline constexpr int kMaxFrameWidth = 1920;
inline constexpr int kMaxFrameHeight = 1080;
inline constexpr int kMinJpegQuality = 1;
inline constexpr int kMaxJpegQuality = 100;
inline constexpr double kMinCameraDistance = 1.05;  // just outside the bounding sphere
inline constexpr double kMaxCameraDistance = 100;
inline constexpr double kMinFieldOfView = 5;        // degrees
inline constexpr double kMaxFieldOfView = 120;
inline constexpr double kMaxElevation = 1.55;        // rad, short of the poles (the up vector)

struct Camera {
  double azimuth = 0.6;    // rad, any finite value
  double elevation = 0.3;  // rad, -kMaxElevation .. kMaxElevation
  double distance = 3;     // bounding radii, kMinCameraDistance .. kMaxCameraDistance
  double fovDegrees = 40;  // kMinFieldOfView .. kMaxFieldOfView
  friend bool operator==(const Camera&, const Camera&) = default;
};

/// What one observer watches. Observers with equal views share one rendering.
struct View {
  int width = 640;   // kMinFrameSide .. kMaxFrameWidth
  int height = 480;  // kMinFrameSide .. kMaxFrameHeight
  int quality = 80;  // JPEG, kMinJpegQuality .. kMaxJpegQuality
  bool tint = false; // each actor's tiles in its own colour (the partition overlay)
  Camera camera;
  friend bool operator==(const View&, const View&) = default;
};

nlohmann::json toJson(const Camera& camera);
nlohmann::json toJson(const View& view);
/// Parses and validates; json_fields::FieldError naming the field under `where`
/// ("view.camera.distance: must be a number from 1.05 to 100, got 0.5").
Camera cameraFromJson(const nlohmann::json& json, std::string_view where = "camera");
View viewFromJson(const nlohmann::json& json, std::string_view where = "view");

/// What a rendered frame says of itself.
struct FrameMeta {
  std::uint64_t view = 0;              // the coordinator's id of the View it shows
  std::uint64_t frame = 0;             // the renderer's count of frames of this view, from 1
  std::uint64_t step = 0;              // the rendering peer's simulated step (lockstep: the session's)
  double time = 0;                     // s, simulated, of the state drawn
  std::uint64_t partitionVersion = 0;  // of the plan whose owners tint the tiles
  int levelDrawn = 1;                  // grid level of the surface drawn
  std::uint64_t triangles = 0;         // triangles drawn
  std::uint64_t pokes = 0;             // pokes the rendering peer had heard of when it drew this
  double renderMs = 0;                 // drawing, reading back and JPEG encoding
  View viewSpec;                       // the view drawn (size, camera, tint)
};

nlohmann::json toJson(const FrameMeta& meta);
/// json_fields::FieldError naming the field under `where`.
FrameMeta frameMetaFromJson(const nlohmann::json& json, std::string_view where = "frame");

inline constexpr std::size_t kMaxFrameMetaBytes = 4096;
inline constexpr std::size_t kMaxFrameBytes = 4u << 20;  // a whole message: metadata and JPEG

/// The frame message above; invalid_argument when the metadata is over kMaxFrameMetaBytes or the
/// message over kMaxFrameBytes.
std::vector<std::byte> encodeFrame(const FrameMeta& meta, std::span<const std::byte> jpeg);

struct DecodedFrame {
  std::optional<FrameMeta> meta;      // set on success
  std::span<const std::byte> jpeg;    // into the decoded bytes
  std::string error;                  // why not, on failure ("frame: bad magic ...")
};
/// Hostile bytes: every length checked; never throws.
DecodedFrame decodeFrame(std::span<const std::byte> bytes);

}  // namespace membrane::protocol
