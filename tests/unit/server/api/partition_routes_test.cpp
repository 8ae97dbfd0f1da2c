// /api/v1/sessions/{id}/partition: a request with a new point of interest makes a plan in which
// that point's tile is the asker's; who may ask for whom.
#include <gtest/gtest.h>

#include "api_test_support.hpp"
#include "membrane/planner/partition_planner.hpp"

namespace membrane::api::test {
namespace {

TEST(Coordinator, PartitionRequestsMoveThePointOfInterest) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const Joined a = join(c, s, "actor", 40000, 10);
  const Joined b = join(c, s, "actor", 40001, 9000);
  const Joined v = join(c, s, "viewer", 40002);
  const std::string route = "/api/v1/sessions/" + s.id + "/partition";
  const auto ask = [&](protocol::PeerId peer, int face, const std::string& token) {
    return handle(c, makeRequest(verb::post, route,
                                json{{"peer_id", peer}, {"point_of_interest", {{"level", 6}, {"face", face}}}}.dump(), token));
  };
  const std::uint64_t before = bodyOf(handle(c, makeRequest(verb::get, route)))["version"];
  Response r = ask(a.id, 12000, a.token);
  ASSERT_EQ(r.result_int(), 200) << r.body();
  const auto plan = protocol::partitionPlanFromJson(bodyOf(r));
  EXPECT_EQ(plan.version, before + 1);

  // The tile of the new point is a's.
  EXPECT_EQ(plan.owners.at(planner::PartitionPlanner(6).tileOf({6, 12000})), a.id);

  EXPECT_EQ(ask(a.id, 5, b.token).result_int(), 403);
  EXPECT_EQ(ask(v.id, 5, v.token).result_int(), 409);
  EXPECT_EQ(ask(77, 5, s.owner).result_int(), 404);
  EXPECT_EQ(ask(b.id, 5, s.owner).result_int(), 200) << "the owner may move anyone's point";
}

}  // namespace
}  // namespace membrane::api::test
