// Request targets: split into decoded segments and query parameters, and what no route can mean
// refused before any route sees it.
#include "membrane/api/request_target.hpp"

#include <gtest/gtest.h>

namespace membrane::api::test {
namespace {

TEST(RequestTarget, SplitsAndRefusesWhatNoRouteMeans) {
  const auto t = parseTarget("/api/v1/sessions/ab%20c?after=3&x=a+b");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->segments, (std::vector<std::string>{"api", "v1", "sessions", "ab c"}));
  EXPECT_EQ(t->query.at("after"), "3");
  EXPECT_EQ(t->query.at("x"), "a b");
  EXPECT_TRUE(parseTarget("/")->segments.empty());
  for (const char* bad : {"", "relative", "/a/../b", "/a/./b", "/a//b", "/%zz", "/%4", "/a%00b", "/..", "/?k=%"}) {
    EXPECT_FALSE(parseTarget(bad)) << bad;
  }
}

}  // namespace
}  // namespace membrane::api::test
