#include "membrane/bench/stream.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

namespace membrane::bench {
namespace {

// Kept out of line so the compiler sees three arbitrary arrays and one arbitrary scalar.
[[gnu::noinline]] void triad(double* a, const double* b, const double* c, double s, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
}

}  // namespace

StreamTriadResult measureStreamTriad(const StreamTriadOptions& options) {
  if (options.repetitions < 1) {
    throw std::invalid_argument("stream triad: repetitions must be at least 1, got " +
                                std::to_string(options.repetitions));
  }
  if (options.bytesPerArray < (std::size_t(1) << 20)) {
    throw std::invalid_argument("stream triad: arrays of " + std::to_string(options.bytesPerArray) +
                                " bytes would fit a cache; use at least 1 MiB (32 MiB by default)");
  }
  const std::size_t n = options.bytesPerArray / sizeof(double);
  // Written before timing, so that every page is mapped (STREAM's first touch).
  std::vector<double> a(n, 1.0), b(n, 2.0), c(n, 0.5);
  const double s = 3.0;

  triad(a.data(), b.data(), c.data(), s, n);  // warm-up
  std::vector<double> seconds;
  seconds.reserve(std::size_t(options.repetitions));
  for (int k = 0; k < options.repetitions; ++k) {
    const auto start = std::chrono::steady_clock::now();
    triad(a.data(), b.data(), c.data(), s, n);
    const auto stop = std::chrono::steady_clock::now();
    seconds.push_back(std::chrono::duration<double>(stop - start).count());
  }
  std::sort(seconds.begin(), seconds.end());
  const double bytes = 24.0 * double(n);

  StreamTriadResult result;
  result.elements = n;
  result.repetitions = options.repetitions;
  const std::size_t m = seconds.size() / 2;
  const double medianSeconds = seconds.size() % 2 == 1 ? seconds[m] : 0.5 * (seconds[m - 1] + seconds[m]);
  result.medianGBs = bytes / medianSeconds / 1e9;
  result.bestGBs = bytes / seconds.front() / 1e9;
  for (const double x : a) result.checksum += x;
  return result;
}

}  // namespace membrane::bench
