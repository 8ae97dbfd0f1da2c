#pragma once
// Poke: a user's force on the surface (DESIGN.md, "Physics": f, the users' pokes). Scripted in
// scenes, sent by actors through the coordinator, applied by the peer that owns the face.
//
// A poke pushes with forceNewtons along the surface's outward normal (negative pulls inward)
// at the point of a face given by barycentric weights of its three nodes (TetraGrid's
// counter-clockwise order), spread over a disc of the given radius (0: a point force), from
// onsetSeconds for durationSeconds of simulated time. The face is numbered on the grid of
// `level`, which need not be the physics level: a peer maps it onto its own grid.
//
// JSON (snake_case; scenes and the API): {"level": 6, "face": 120, "barycentric": [a, b, c],
// "force_n": 2.5, "radius_m": 0.05, "onset_s": 0, "duration_s": 0.5}. level, face,
// barycentric, force_n and duration_s are required; radius_m and onset_s default to 0.

#include <array>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::protocol {

/// How far the barycentric weights may sum from 1.
inline constexpr double kBarycentricTolerance = 1e-9;

struct Poke {
  int level = kMinLevel;                              // grid level that `face` refers to
  FaceId face = 0;                                    // 0 .. 4N^2 - 1 on that level
  std::array<double, 3> barycentric{1.0 / 3, 1.0 / 3, 1.0 / 3};  // >= 0, sum 1
  double forceNewtons = 0;                            // N, along the outward normal; finite
  double radius = 0;                                  // m, >= 0, finite
  double onsetSeconds = 0;                            // s, >= 0, finite
  double durationSeconds = 1;                         // s, > 0, finite
  friend bool operator==(const Poke&, const Poke&) = default;
};

/// The first fault of a poke, naming the JSON field under `where`
/// (e.g. "poke.face: 70000 is not a face of the level-6 grid (0..16383)"); nullopt if valid.
std::optional<std::string> validate(const Poke& poke, std::string_view where = "poke");

nlohmann::json toJson(const Poke& poke);

/// Parses and validates; json_fields::FieldError (a std::invalid_argument) with the field path
/// under `where` for a value that is not an object, a missing or unknown field, a wrong JSON type
/// or an invalid value.
Poke pokeFromJson(const nlohmann::json& json, std::string_view where = "poke");

}  // namespace membrane::protocol
