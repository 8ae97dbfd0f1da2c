#include "membrane/net/fault_injector.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace membrane::net {

using std::chrono::microseconds;

namespace {

std::string formatNumber(double value) {
  std::array<char, 32> text{};
  const auto [end, ec] = std::to_chars(text.data(), text.data() + text.size(), value);  // shortest round trip
  return ec == std::errc() ? std::string(text.data(), end) : std::string("?");
}

std::string formatDuration(microseconds value) {
  const auto us = value.count();
  if (us != 0 && us % 1'000'000 == 0) return std::to_string(us / 1'000'000) + "s";
  if (us % 1000 == 0) return std::to_string(us / 1000) + "ms";
  return std::to_string(us) + "us";
}

[[noreturn]] void reject(std::string_view label, std::string_view key, const std::string& why) {
  throw std::invalid_argument(std::string(label) + ": " + std::string(key) + ": " + why);
}

void checkProbability(std::string_view label, std::string_view key, double value, std::string_view written) {
  if (!(value >= 0 && value <= 1)) reject(label, key, "must be from 0 to 1, got " + std::string(written));
}

void checkDuration(std::string_view label, std::string_view key, microseconds value, std::string_view written) {
  if (value < microseconds(0) || value > kMaxFaultDelay) {
    reject(label, key, "must be from 0 to " + formatDuration(kMaxFaultDelay) + ", got " + std::string(written));
  }
}

std::optional<double> parseNumber(std::string_view text) {
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

double parseProbability(std::string_view label, std::string_view key, std::string_view text) {
  const auto value = parseNumber(text);
  if (!value) reject(label, key, "not a number: " + std::string(text));
  checkProbability(label, key, *value, text);
  return *value;
}

microseconds parseDuration(std::string_view label, std::string_view key, std::string_view text) {
  // The unit is the trailing letters: "50ms", "1.5s", "250us".
  const auto digits = text.find_last_not_of("abcdefghijklmnopqrstuvwxyz");
  const std::string_view number = text.substr(0, digits == std::string_view::npos ? 0 : digits + 1);
  const std::string_view unit = text.substr(number.size());
  double scale = 0;
  if (unit == "us") scale = 1;
  else if (unit == "ms") scale = 1e3;
  else if (unit == "s") scale = 1e6;
  else reject(label, key, "needs a unit, us, ms or s: " + std::string(text));
  const auto value = parseNumber(number);
  if (!value) reject(label, key, "not a duration: " + std::string(text));
  const double us = *value * scale;
  // Range-checked as a double first: a huge value must not overflow the integer conversion.
  if (!(us >= 0 && us <= double(kMaxFaultDelay.count()))) {
    reject(label, key, "must be from 0 to " + formatDuration(kMaxFaultDelay) + ", got " + std::string(text));
  }
  return microseconds(std::llround(us));
}

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t") - first + 1);
}

}  // namespace

bool FaultConfig::faulty() const noexcept {
  return loss > 0 || duplication > 0 || reordering > 0 || delay > microseconds(0) || jitter > microseconds(0);
}

void validateFaultConfig(const FaultConfig& config, std::string_view label) {
  checkProbability(label, "loss", config.loss, formatNumber(config.loss));
  checkProbability(label, "dup", config.duplication, formatNumber(config.duplication));
  checkProbability(label, "reorder", config.reordering, formatNumber(config.reordering));
  checkDuration(label, "delay", config.delay, formatDuration(config.delay));
  checkDuration(label, "jitter", config.jitter, formatDuration(config.jitter));
  checkDuration(label, "hold", config.hold, formatDuration(config.hold));
}

FaultConfig parseFaultConfig(std::string_view text, std::string_view label) {
  FaultConfig config;
  if (trim(text).empty()) return config;
  static constexpr std::array<std::string_view, 8> kKeys = {"loss",   "dup",  "reorder", "delay",
                                                            "jitter", "dist", "hold",    "seed"};
  std::array<bool, kKeys.size()> seen{};
  for (std::size_t start = 0; start <= text.size();) {
    auto comma = text.find(',', start);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string_view item = trim(text.substr(start, comma - start));
    start = comma + 1;
    if (item.empty()) throw std::invalid_argument(std::string(label) + ": an empty item (a stray comma?)");
    const auto equals = item.find('=');
    const std::string_view key = trim(item.substr(0, equals));
    if (equals == std::string_view::npos) reject(label, key, "expected key=value");
    const std::string_view value = trim(item.substr(equals + 1));
    const auto known = std::find(kKeys.begin(), kKeys.end(), key);
    if (known == kKeys.end()) {
      reject(label, key, "unknown key (loss, dup, reorder, delay, jitter, dist, hold, seed)");
    }
    bool& once = seen[std::size_t(known - kKeys.begin())];
    if (once) reject(label, key, "given twice");
    once = true;
    if (key == "loss") {
      config.loss = parseProbability(label, key, value);
    } else if (key == "dup") {
      config.duplication = parseProbability(label, key, value);
    } else if (key == "reorder") {
      config.reordering = parseProbability(label, key, value);
    } else if (key == "delay") {
      config.delay = parseDuration(label, key, value);
    } else if (key == "jitter") {
      config.jitter = parseDuration(label, key, value);
    } else if (key == "hold") {
      config.hold = parseDuration(label, key, value);
    } else if (key == "dist") {
      if (value == "uniform") config.distribution = JitterDistribution::uniform;
      else if (value == "normal") config.distribution = JitterDistribution::normal;
      else reject(label, key, "must be uniform or normal, got " + std::string(value));
    } else {  // seed
      std::uint64_t seed = 0;
      const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), seed);
      if (value.empty() || ec != std::errc() || end != value.data() + value.size()) {
        reject(label, key, "not an unsigned 64-bit integer: " + std::string(value));
      }
      config.seed = seed;
    }
  }
  return config;
}

std::string formatFaultConfig(const FaultConfig& config) {
  return "loss=" + formatNumber(config.loss) + ",dup=" + formatNumber(config.duplication) +
         ",reorder=" + formatNumber(config.reordering) + ",delay=" + formatDuration(config.delay) +
         ",jitter=" + formatDuration(config.jitter) +
         ",dist=" + (config.distribution == JitterDistribution::normal ? "normal" : "uniform") +
         ",hold=" + formatDuration(config.hold) + ",seed=" + std::to_string(config.seed);
}

FaultInjector::FaultInjector(UdpSocket& socket, FaultConfig config)
    : FaultInjector(Sink([&socket](const UdpEndpoint& to, std::span<const std::byte> bytes) {
                      socket.sendTo(to, bytes);  // the socket counts its own errors
                    }),
                    std::move(config)) {}

FaultInjector::FaultInjector(Sink sink, FaultConfig config) : sink_(std::move(sink)) {
  if (!sink_) throw std::invalid_argument("FaultInjector: the sink is empty");
  configure(config);
}

void FaultInjector::configure(const FaultConfig& config) {
  validateFaultConfig(config);
  config_ = config;
  faulty_ = config.faulty();
  random_.seed(config.seed);
  spareNormal_.reset();
}

double FaultInjector::uniform01() noexcept {
  // The top 53 bits as a double in [0, 1): exact, and the same on every platform (the
  // standard's distributions are not specified bit for bit).
  return double(random_() >> 11) * 0x1.0p-53;
}

double FaultInjector::standardNormal() noexcept {
  // Box-Muller, both values used. 1 - u keeps the logarithm's argument in (0, 1].
  if (spareNormal_) return std::exchange(spareNormal_, std::nullopt).value();
  const double radius = std::sqrt(-2.0 * std::log(1.0 - uniform01()));
  const double angle = 2.0 * std::numbers::pi * uniform01();
  spareNormal_ = radius * std::sin(angle);
  return radius * std::cos(angle);
}

bool FaultInjector::chance(double probability) noexcept {
  return probability > 0 && uniform01() < probability;  // draws nothing for a fault that is off
}

FaultInjector::TimePoint FaultInjector::dueTime(TimePoint now) noexcept {
  double us = double(config_.delay.count());
  if (config_.jitter > microseconds(0)) {
    const double spread = double(config_.jitter.count());
    us += config_.distribution == JitterDistribution::normal ? spread * standardNormal()
                                                              : spread * (2.0 * uniform01() - 1.0);
  }
  if (us <= 0) return now;  // never before it was sent
  return now + std::chrono::round<Clock::duration>(std::chrono::duration<double, std::micro>(us));
}

void FaultInjector::enqueue(Waiting datagram) {
  // Each datagram queued counts towards releasing those held behind it; a released one leaves
  // right after the datagram that released it (same instant at the earliest, later order).
  const TimePoint overtakerDue = datagram.due;
  queue_.push(std::move(datagram));
  for (auto held = held_.begin(); held != held_.end();) {
    if (--held->overtakesLeft > 0) {
      ++held;
      continue;
    }
    held->datagram.due = std::max(held->datagram.due, overtakerDue);
    held->datagram.order = nextOrder_++;
    queue_.push(std::move(held->datagram));
    ++counters_.reordered;
    held = held_.erase(held);
  }
}

void FaultInjector::send(const UdpEndpoint& to, std::span<const std::byte> bytes, TimePoint now) {
  if (!enabled_ || !faulty_) {  // pass-through: nothing copied, nothing drawn
    ++counters_.forwarded;
    sink_(to, bytes);
    return;
  }
  if (chance(config_.loss)) {
    ++counters_.dropped;
    return;
  }
  const bool twice = chance(config_.duplication);
  const bool holdBack = chance(config_.reordering);
  for (int copy = 0; copy < (twice ? 2 : 1); ++copy) {
    if (copy == 1) ++counters_.duplicated;
    Waiting datagram{dueTime(now), nextOrder_++, to, std::vector<std::byte>(bytes.begin(), bytes.end())};
    if (datagram.due > now) ++counters_.delayed;
    if (copy == 0 && holdBack) {
      const int overtakes = 1 + int(uniform01() * 3.0);  // 1, 2 or 3
      const TimePoint deadline = datagram.due + config_.hold;
      held_.push_back(Held{std::move(datagram), overtakes, deadline});
    } else {
      enqueue(std::move(datagram));
    }
  }
  pump(now);
}

std::size_t FaultInjector::pump(TimePoint now) {
  // Held datagrams whose wait ran out join the queue at their own time, not counted as reordered.
  for (auto held = held_.begin(); held != held_.end();) {
    if (held->deadline > now) {
      ++held;
      continue;
    }
    held->datagram.order = nextOrder_++;
    queue_.push(std::move(held->datagram));
    held = held_.erase(held);
  }
  std::size_t sent = 0;
  while (!queue_.empty() && queue_.top().due <= now) {
    // priority_queue gives no mutable top: take the bytes by const reference, send, then pop.
    const Waiting& next = queue_.top();
    ++counters_.forwarded;
    sink_(next.to, next.bytes);
    queue_.pop();
    ++sent;
  }
  return sent;
}

std::optional<FaultInjector::TimePoint> FaultInjector::nextDue() const noexcept {
  std::optional<TimePoint> due;
  if (!queue_.empty()) due = queue_.top().due;
  for (const Held& held : held_) {
    if (!due || held.deadline < *due) due = held.deadline;
  }
  return due;
}

}  // namespace membrane::net
