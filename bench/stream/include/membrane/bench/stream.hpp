#pragma once
// The machine's sustainable memory bandwidth, as STREAM measures it (McCalpin): the triad
// a[i] = b[i] + s * c[i] over three arrays of doubles too large for any cache, counted as
// 24 bytes per element (two reads and one write; the write-allocate read is not counted).
// Single-threaded, like the kernels it is compared with.

#include <cstddef>

namespace membrane::bench {

struct StreamTriadOptions {
  std::size_t bytesPerArray = std::size_t(32) << 20;  // >= 32 MiB each, as the benchmark asks
  int repetitions = 7;                                // timed runs after one warm-up, >= 1
};

struct StreamTriadResult {
  double medianGBs = 0;  // GB/s, 1e9 bytes per second
  double bestGBs = 0;
  std::size_t elements = 0;
  int repetitions = 0;
  double checksum = 0;   // sum of a[], so the runs cannot be optimised away
};

/// invalid_argument for repetitions < 1 or arrays under 1 MiB.
StreamTriadResult measureStreamTriad(const StreamTriadOptions& options = {});

}  // namespace membrane::bench
