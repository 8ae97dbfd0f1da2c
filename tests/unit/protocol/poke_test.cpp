// Poke: validation names the faulty field; JSON round-trips and rejects missing, unknown and
// mistyped fields with their path.
#include "membrane/protocol/poke.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace membrane::protocol {
namespace {

using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

Poke typicalPoke() {
  Poke poke;
  poke.level = 6;
  poke.face = 16383;  // the last face of level 6
  poke.barycentric = {0.2, 0.3, 0.5};
  poke.forceNewtons = -2.5;
  poke.radius = 0.05;
  poke.onsetSeconds = 1.5;
  poke.durationSeconds = 0.25;
  return poke;
}

bool startsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }

TEST(Poke, DefaultAndTypicalPokesAreValid) {
  EXPECT_EQ(validate(Poke{}), std::nullopt);
  EXPECT_EQ(validate(typicalPoke()), std::nullopt);
  Poke corner = typicalPoke();
  corner.barycentric = {1, 0, 0};
  corner.radius = 0;
  corner.onsetSeconds = 0;
  corner.forceNewtons = 0;
  EXPECT_EQ(validate(corner), std::nullopt);
}

TEST(Poke, EveryLevelAcceptsExactlyItsFaces) {
  for (int level = kMinLevel; level <= kMaxLevel; ++level) {
    Poke poke = typicalPoke();
    poke.level = level;
    const TetraGrid grid(level);
    poke.face = FaceId(grid.triangleCount() - 1);
    EXPECT_EQ(validate(poke), std::nullopt) << "level " << level;
    poke.face = FaceId(grid.triangleCount());
    EXPECT_NE(validate(poke), std::nullopt) << "level " << level;
  }
}

TEST(Poke, AFaceOutsideTheGridIsNamedWithTheRange) {
  Poke poke = typicalPoke();
  poke.face = 70000;
  EXPECT_EQ(validate(poke), "poke.face: 70000 is not a face of the level-6 grid (0..16383)");
  EXPECT_EQ(validate(poke, "scene.pokes[2]"),
            "scene.pokes[2].face: 70000 is not a face of the level-6 grid (0..16383)");
}

struct FieldFault {
  std::string field;  // the path validate() must start its message with, after "poke."
  std::function<void(Poke&)> spoil;
};

TEST(Poke, EachInvalidFieldIsNamed) {
  const std::vector<FieldFault> faults = {
      {"level", [](Poke& p) { p.level = 0; }},
      {"level", [](Poke& p) { p.level = 12; }},
      {"face", [](Poke& p) { p.face = 16384; }},
      {"barycentric[0]", [](Poke& p) { p.barycentric = {-0.1, 0.6, 0.5}; }},
      {"barycentric[1]", [](Poke& p) { p.barycentric = {0.5, kNaN, 0.5}; }},
      {"barycentric[2]", [](Poke& p) { p.barycentric = {0.5, 0.5, kInf}; }},
      {"barycentric", [](Poke& p) { p.barycentric = {0.5, 0.5, 0.5}; }},
      {"barycentric", [](Poke& p) { p.barycentric = {0, 0, 0}; }},
      {"force_n", [](Poke& p) { p.forceNewtons = kNaN; }},
      {"force_n", [](Poke& p) { p.forceNewtons = -kInf; }},
      {"radius_m", [](Poke& p) { p.radius = -0.01; }},
      {"radius_m", [](Poke& p) { p.radius = kInf; }},
      {"onset_s", [](Poke& p) { p.onsetSeconds = -1; }},
      {"onset_s", [](Poke& p) { p.onsetSeconds = kNaN; }},
      {"duration_s", [](Poke& p) { p.durationSeconds = 0; }},
      {"duration_s", [](Poke& p) { p.durationSeconds = -1; }},
      {"duration_s", [](Poke& p) { p.durationSeconds = kInf; }},
      {"duration_s", [](Poke& p) { p.durationSeconds = kNaN; }},
  };
  for (const FieldFault& fault : faults) {
    Poke poke = typicalPoke();
    fault.spoil(poke);
    const std::optional<std::string> error = validate(poke);
    ASSERT_TRUE(error.has_value()) << fault.field;
    EXPECT_TRUE(startsWith(*error, "poke." + fault.field + ": ")) << *error;
  }
}

TEST(Poke, BarycentricSumToleranceIsOneInABillion) {
  Poke poke = typicalPoke();
  poke.barycentric = {0.5, 0.5, 4e-10};
  EXPECT_EQ(validate(poke), std::nullopt);
  poke.barycentric = {0.5, 0.5, 3e-9};
  EXPECT_NE(validate(poke), std::nullopt);
  poke.barycentric = {0.5, 0.5 - 3e-9, 0};
  EXPECT_NE(validate(poke), std::nullopt);
}

TEST(PokeJson, UsesTheDocumentedFieldNames) {
  const json j = toJson(typicalPoke());
  EXPECT_EQ(j, json::parse(R"({"level": 6, "face": 16383, "barycentric": [0.2, 0.3, 0.5], "force_n": -2.5,
                               "radius_m": 0.05, "onset_s": 1.5, "duration_s": 0.25})"));
}

TEST(PokeJson, RoundTripsThroughTextExactly) {
  Poke poke = typicalPoke();
  poke.barycentric = {1.0 / 3, 1.0 / 7, 1 - 1.0 / 3 - 1.0 / 7};
  poke.forceNewtons = 0.1 + 0.2;
  const Poke back = pokeFromJson(json::parse(toJson(poke).dump()));
  EXPECT_EQ(back, poke);
}

TEST(PokeJson, RadiusAndOnsetDefaultToZero) {
  const Poke poke = pokeFromJson(
      json::parse(R"({"level": 3, "face": 5, "barycentric": [1, 0, 0], "force_n": 1, "duration_s": 2})"));
  EXPECT_EQ(poke.radius, 0);
  EXPECT_EQ(poke.onsetSeconds, 0);
  EXPECT_EQ(poke.level, 3);
  EXPECT_EQ(poke.face, 5u);
}

TEST(PokeJson, IntegralFloatsAreIntegersAsInJsonSchema) {
  json j = toJson(typicalPoke());
  j["level"] = 6.0;
  j["face"] = 12.0;
  const Poke poke = pokeFromJson(j);
  EXPECT_EQ(poke.level, 6);
  EXPECT_EQ(poke.face, 12u);
}

std::string pokeError(const json& j, std::string_view where = "poke") {
  try {
    (void)pokeFromJson(j, where);
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  ADD_FAILURE() << "accepted " << j.dump();
  return {};
}

TEST(PokeJson, MissingRequiredFieldsAreNamed) {
  for (const char* field : {"level", "face", "barycentric", "force_n", "duration_s"}) {
    json j = toJson(typicalPoke());
    j.erase(field);
    EXPECT_EQ(pokeError(j), "poke." + std::string(field) + ": missing (required)");
  }
}

TEST(PokeJson, WrongTypesAreNamed) {
  const std::vector<std::pair<std::string, json>> faults = {
      {"level", "6"},          {"level", 6.5},          {"level", true},        {"level", json()},
      {"face", -1},            {"face", 1.5},           {"face", "0"},          {"face", 5e9},
      {"barycentric", 0.5},    {"barycentric", {0.5, 0.5}}, {"force_n", "strong"}, {"force_n", false},
      {"radius_m", json::array()}, {"onset_s", json::object()}, {"duration_s", "1s"},
  };
  for (const auto& [field, value] : faults) {
    json j = toJson(typicalPoke());
    j[field] = value;
    const std::string error = pokeError(j);
    EXPECT_TRUE(startsWith(error, "poke." + field + ": ")) << field << " = " << value.dump() << ": " << error;
  }
  json j = toJson(typicalPoke());
  j["barycentric"][1] = "a third";
  EXPECT_TRUE(startsWith(pokeError(j), "poke.barycentric[1]: ")) << pokeError(j);
}

TEST(PokeJson, ValuesAreValidatedWithTheirPath) {
  json j = toJson(typicalPoke());
  j["face"] = 70000;
  EXPECT_EQ(pokeError(j, "scene.pokes[0]"), "scene.pokes[0].face: 70000 is not a face of the level-6 grid (0..16383)");
  j = toJson(typicalPoke());
  j["level"] = 14;
  EXPECT_EQ(pokeError(j), "poke.level: must be an integer from 1 to 11, got 14");
  j = toJson(typicalPoke());
  j["duration_s"] = 0;
  EXPECT_TRUE(startsWith(pokeError(j), "poke.duration_s: ")) << pokeError(j);
}

TEST(PokeJson, UnknownFieldsAndNonObjectsAreRejected) {
  json j = toJson(typicalPoke());
  j["colour"] = "red";
  EXPECT_TRUE(startsWith(pokeError(j), "poke.colour: unknown field")) << pokeError(j);
  j = toJson(typicalPoke());
  j["odd key"] = 1;
  EXPECT_TRUE(startsWith(pokeError(j), "poke[\"odd key\"]: unknown field")) << pokeError(j);
  for (const json& notObject : {json(), json(3), json("poke"), json::array({1, 2})}) {
    EXPECT_TRUE(startsWith(pokeError(notObject), "poke: must be an object")) << pokeError(notObject);
  }
}

}  // namespace
}  // namespace membrane::protocol
