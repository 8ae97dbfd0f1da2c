#include "membrane/net/rate_limit.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace membrane::net {

SenderRateLimit::SenderRateLimit(double perSecond, std::size_t maxSenders) : perSecond_(perSecond), maxSenders_(maxSenders) {
  if (!(perSecond >= 0) || !std::isfinite(perSecond)) {
    throw std::invalid_argument("datagrams per second per sender must be a number >= 0, got " + std::to_string(perSecond));
  }
  if (maxSenders == 0) throw std::invalid_argument("the rate limit must track at least one sender");
}

bool SenderRateLimit::take(Bucket& bucket, Clock::time_point now) const {
  const double elapsed = std::chrono::duration<double>(now - bucket.last).count();
  if (elapsed > 0) {
    bucket.tokens = std::min(perSecond_, bucket.tokens + elapsed * perSecond_);  // a second of burst
    bucket.last = now;
  }
  if (bucket.tokens < 1) return false;
  bucket.tokens -= 1;
  return true;
}

void SenderRateLimit::forgetIdle(Clock::time_point now) {
  for (auto it = buckets_.begin(); it != buckets_.end();) {
    it = now - it->second.last >= std::chrono::seconds(1) ? buckets_.erase(it) : std::next(it);
  }
}

bool SenderRateLimit::admit(const UdpEndpoint& from, Clock::time_point now) {
  if (perSecond_ == 0) return true;
  auto found = buckets_.find(from);
  if (found == buckets_.end()) {
    if (buckets_.size() >= maxSenders_) forgetIdle(now);
    if (buckets_.size() >= maxSenders_) {
      if (!overflowStarted_) {
        overflow_ = {perSecond_, now};
        overflowStarted_ = true;
      }
      return take(overflow_, now);
    }
    found = buckets_.emplace(from, Bucket{perSecond_, now}).first;  // a new sender starts with a full second
  }
  return take(found->second, now);
}

}  // namespace membrane::net
