// /api/v1/sessions/{id}/geometry: a .mgrid upload is checked (type, token, bytes, level) and reads
// back byte for byte.
#include <gtest/gtest.h>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

TEST(Coordinator, GeometryRoundTripsAndIsChecked) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c, 2, 3);
  const std::string route = "/api/v1/sessions/" + s.id + "/geometry";
  EXPECT_EQ(handle(c, makeRequest(verb::get, route)).result_int(), 404);

  const std::string body = mgridBytes(3);
  EXPECT_EQ(handle(c, makeRequest(verb::put, route, body, s.owner, "application/json")).result_int(), 415);
  EXPECT_EQ(handle(c, makeRequest(verb::put, route, body, {}, "application/octet-stream")).result_int(), 401);
  std::string corrupt = body;
  corrupt[100] ^= 1;
  Response r = handle(c, makeRequest(verb::put, route, corrupt, s.owner, "application/octet-stream"));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["field"], "body");
  EXPECT_EQ(handle(c, makeRequest(verb::put, route, body, s.owner, "application/octet-stream")).result_int(), 204);
  r = handle(c, makeRequest(verb::get, route));
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body(), body);
  EXPECT_TRUE(bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["has_geometry"]);

  // A file of another level than the scene's geometry.level.
  const Created other = createSession(c, 2, 4);
  r = handle(c, makeRequest(verb::put, "/api/v1/sessions/" + other.id + "/geometry", body, other.owner, "application/octet-stream"));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_NE(errorOf(r)["message"].get<std::string>().find("level 3"), std::string::npos) << r.body();
}

}  // namespace
}  // namespace membrane::api::test
