// peer/net/rate_limit.hpp on an injected clock: each sender address gets a second of its rate at
// once and the rate after; senders do not share; the table stays bounded, forgets idle senders
// and makes a crowd beyond it share one bucket.
#include "membrane/net/rate_limit.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

namespace membrane::net {
namespace {

using namespace std::chrono_literals;

UdpEndpoint sender(unsigned port) { return UdpEndpoint(boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)); }

int admitted(SenderRateLimit& limit, const UdpEndpoint& from, int tries, SenderRateLimit::Clock::time_point at) {
  int taken = 0;
  for (int i = 0; i < tries; ++i) taken += limit.admit(from, at) ? 1 : 0;
  return taken;
}

TEST(SenderRateLimit, ASecondOfBurstThenTheRate) {
  SenderRateLimit limit(100);
  const auto t0 = SenderRateLimit::Clock::time_point() + 1000s;
  EXPECT_EQ(admitted(limit, sender(1), 150, t0), 100);
  EXPECT_EQ(admitted(limit, sender(1), 100, t0 + 500ms), 50);   // half a second: half the rate
  EXPECT_EQ(admitted(limit, sender(1), 500, t0 + 5500ms), 100);  // never more than a second's worth
  // Another address has its own bucket, full.
  EXPECT_EQ(admitted(limit, sender(2), 150, t0 + 5500ms), 100);
}

TEST(SenderRateLimit, ZeroIsNoLimitAndBadRatesAreRefused) {
  SenderRateLimit none(0);
  EXPECT_EQ(admitted(none, sender(1), 10000, SenderRateLimit::Clock::now()), 10000);
  EXPECT_EQ(none.tracked(), 0u);
  EXPECT_THROW(SenderRateLimit(-1), std::invalid_argument);
  EXPECT_THROW(SenderRateLimit(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  EXPECT_THROW(SenderRateLimit(std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_THROW(SenderRateLimit(10, 0), std::invalid_argument);
}

TEST(SenderRateLimit, TheTableStaysBoundedAndACrowdSharesOneBucket) {
  SenderRateLimit limit(10, 4);
  const auto t0 = SenderRateLimit::Clock::time_point() + 1000s;
  for (unsigned port = 1; port <= 4; ++port) EXPECT_EQ(admitted(limit, sender(port), 10, t0), 10);
  EXPECT_EQ(limit.tracked(), 4u);
  // Four more addresses while the table is full and busy: together they get one bucket's worth.
  int crowd = 0;
  for (unsigned port = 5; port <= 8; ++port) crowd += admitted(limit, sender(port), 10, t0 + 100ms);
  EXPECT_EQ(crowd, 10);
  EXPECT_EQ(limit.tracked(), 4u);
  // The first four keep their own buckets (refilled by 100 ms: one each).
  EXPECT_EQ(admitted(limit, sender(1), 10, t0 + 100ms), 1);
  // A second later the idle ones are forgotten and a newcomer gets a bucket of its own.
  EXPECT_EQ(admitted(limit, sender(9), 20, t0 + 1200ms), 10);
  EXPECT_LE(limit.tracked(), 4u);
}

}  // namespace
}  // namespace membrane::net
