// Endpoints: what --listen, the API's peer endpoints and --udp accept, and what they refuse.
#include "membrane/protocol/endpoint.hpp"

#include <gtest/gtest.h>

namespace membrane::protocol {
namespace {

TEST(Endpoint, ReadsIPv4AndBracketedIPv6WithTheirPort) {
  const auto v4 = parseEndpoint("127.0.0.1:8080");
  ASSERT_TRUE(v4);
  EXPECT_EQ(v4->address, "127.0.0.1");
  EXPECT_EQ(v4->port, 8080);
  EXPECT_FALSE(v4->v6);

  const auto v6 = parseEndpoint("[::1]:5000");
  ASSERT_TRUE(v6);
  EXPECT_EQ(v6->address, "::1");
  EXPECT_EQ(v6->port, 5000);
  EXPECT_TRUE(v6->v6);

  const auto zoned = parseEndpoint("[fe80::1%eth0]:9000");
  ASSERT_TRUE(zoned);
  EXPECT_EQ(zoned->address, "fe80::1%eth0");

  EXPECT_EQ(parseEndpoint("0.0.0.0:0")->port, 0) << "port 0: any free port, where one is bound";
  EXPECT_EQ(parseEndpoint("10.0.0.2:65535")->port, 65535);
  EXPECT_EQ(parseEndpoint("[::ffff:1.2.3.4]:1")->address, "::ffff:1.2.3.4");
}

TEST(Endpoint, RefusesNamesUnbracketedIPv6AndBadPorts) {
  for (const char* bad : {"", ":", "127.0.0.1", "127.0.0.1:", ":80", "localhost:80", "::1:5", "[127.0.0.1]:5",
                          "[::1]", "[::1:5", "::1]:5", "127.0.0.1:65536", "127.0.0.1:99999999999999999999999",
                          "127.0.0.1:-1", "127.0.0.1:+1", "127.0.0.1: 1", "127.0.0.1:1x", "127.1:80", "1.2.3.4.5:6",
                          "256.0.0.1:1", "[fe80::1%]:1", "[fe80::1%a b]:1", "[]:1", "127.0.0.1:8080 "}) {
    EXPECT_FALSE(parseEndpoint(bad)) << bad;
  }
}

}  // namespace
}  // namespace membrane::protocol
