# bench/stream: the STREAM triad (stream.hpp), the bandwidth the subdivision and physics
# benchmarks report their kernels against.
membrane_library(stream_triad SOURCES src/stream.cpp)
