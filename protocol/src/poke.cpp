#include "membrane/protocol/poke.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "membrane/protocol/json_fields.hpp"

namespace membrane::protocol {

using json_fields::formatNumber;

namespace {

std::uint64_t faceCount(int level) {
  const std::uint64_t n = std::uint64_t(1) << level;
  return 4 * n * n;
}

std::string notAFace(const std::string& face, int level) {
  return face + " is not a face of the level-" + std::to_string(level) + " grid (0.." +
         std::to_string(faceCount(level) - 1) + ")";
}

/// The first fault of a poke as a FieldError (the path under `where` as data); nullopt if valid.
std::optional<json_fields::FieldError> firstFault(const Poke& poke, std::string_view where) {
  const std::string w(where);
  if (poke.level < kMinLevel || poke.level > kMaxLevel) {
    return json_fields::FieldError(w + ".level", std::to_string(poke.level) + " is not a grid level (" +
                                                     std::to_string(kMinLevel) + ".." + std::to_string(kMaxLevel) + ")");
  }
  if (std::uint64_t(poke.face) >= faceCount(poke.level)) {
    return json_fields::FieldError(w + ".face", notAFace(std::to_string(poke.face), poke.level));
  }
  double sum = 0;
  for (std::size_t i = 0; i < poke.barycentric.size(); ++i) {
    const double weight = poke.barycentric[i];
    const std::string field = w + ".barycentric[" + std::to_string(i) + "]";
    if (!std::isfinite(weight)) return json_fields::FieldError(field, formatNumber(weight) + " is not finite");
    if (weight < 0) return json_fields::FieldError(field, formatNumber(weight) + " is negative (weights are >= 0)");
    sum += weight;
  }
  if (!(std::fabs(sum - 1) <= kBarycentricTolerance)) {
    return json_fields::FieldError(w + ".barycentric", "weights sum to " + formatNumber(sum) + ", not 1 (within " +
                                                           formatNumber(kBarycentricTolerance) + ")");
  }
  if (!std::isfinite(poke.forceNewtons)) {
    return json_fields::FieldError(w + ".force_n", formatNumber(poke.forceNewtons) + " is not finite");
  }
  if (!std::isfinite(poke.radius) || poke.radius < 0) {
    return json_fields::FieldError(w + ".radius_m", "must be finite and >= 0, got " + formatNumber(poke.radius));
  }
  if (!std::isfinite(poke.onsetSeconds) || poke.onsetSeconds < 0) {
    return json_fields::FieldError(w + ".onset_s", "must be finite and >= 0, got " + formatNumber(poke.onsetSeconds));
  }
  if (!std::isfinite(poke.durationSeconds) || !(poke.durationSeconds > 0)) {
    return json_fields::FieldError(w + ".duration_s", "must be finite and > 0, got " + formatNumber(poke.durationSeconds));
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> validate(const Poke& poke, std::string_view where) {
  if (std::optional<json_fields::FieldError> fault = firstFault(poke, where)) return std::string(fault->what());
  return std::nullopt;
}

nlohmann::json toJson(const Poke& poke) {
  return nlohmann::json{{"level", poke.level},
                        {"face", poke.face},
                        {"barycentric", poke.barycentric},
                        {"force_n", poke.forceNewtons},
                        {"radius_m", poke.radius},
                        {"onset_s", poke.onsetSeconds},
                        {"duration_s", poke.durationSeconds}};
}

Poke pokeFromJson(const nlohmann::json& json, std::string_view where) {
  json_fields::ObjectReader object(json, std::string(where));
  Poke poke;
  // Types and representable ranges here; what the values mean is validate()'s.
  poke.level = int(json_fields::readInteger(object.required("level"), object.pathOf("level"), kMinLevel, kMaxLevel));
  const nlohmann::json& face = object.required("face");
  const std::optional<std::int64_t> faceIndex = json_fields::asInteger(face);
  if (!faceIndex || *faceIndex < 0) {
    json_fields::fieldError(object.pathOf("face"), "must be an integer >= 0, got " + json_fields::describe(face));
  }
  if (std::uint64_t(*faceIndex) >= faceCount(poke.level)) {
    json_fields::fieldError(object.pathOf("face"), notAFace(json_fields::describe(face), poke.level));
  }
  poke.face = FaceId(*faceIndex);
  const std::string barycentricPath = object.pathOf("barycentric");
  const nlohmann::json& weights = json_fields::readArray(object.required("barycentric"), barycentricPath);
  if (weights.size() != poke.barycentric.size()) {
    json_fields::fieldError(barycentricPath, "must hold 3 weights, got " + std::to_string(weights.size()));
  }
  for (std::size_t i = 0; i < poke.barycentric.size(); ++i) {
    poke.barycentric[i] = json_fields::readNumber(weights[i], json_fields::indexPath(barycentricPath, i));
  }
  poke.forceNewtons = json_fields::readNumber(object.required("force_n"), object.pathOf("force_n"));
  poke.radius = 0;
  if (const auto* radius = object.optional("radius_m")) {
    poke.radius = json_fields::readNumber(*radius, object.pathOf("radius_m"));
  }
  poke.onsetSeconds = 0;
  if (const auto* onset = object.optional("onset_s")) {
    poke.onsetSeconds = json_fields::readNumber(*onset, object.pathOf("onset_s"));
  }
  poke.durationSeconds = json_fields::readNumber(object.required("duration_s"), object.pathOf("duration_s"));
  object.finish();
  if (std::optional<json_fields::FieldError> fault = firstFault(poke, where)) throw *fault;
  return poke;
}

}  // namespace membrane::protocol
