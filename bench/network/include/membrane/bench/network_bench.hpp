#pragma once
// bench/network (issue 11, section 5): peers on loopback. This part: replication's bandwidth
// and error per encoding at the paper's size, between two net::TileExchange instances in one
// process over real UDP sockets on 127.0.0.1.
//
// The surface moves as a session's would: session::LocalSession runs the scene
// (scenes/poked-sphere.json unless given: its pokes, its rkf45) at `level` (6: 8,194 distinct
// nodes, 128 tiles at the planning depth) once, and x (and v, for raw_xv) is recorded every
// 1/hz s of simulated time, frames 1 .. round(seconds * hz). Every case then replays the same
// frames through a fresh pair of exchanges (peer 1 sends, peer 2 receives), so the encodings
// are compared on the same motion; the run is not paced in real time: bandwidth is bytes per
// simulated second. A frame's step in the packets is its number.
//
// Per frame, every tile of the planning depth is sent (TileExchange::Mode::Replicate, the
// case's encoding; quantised, as coarse tiles where they fit unless the case turns merging off)
// in bursts of about kNetworkBurstDatagrams tiles, whole groups under one coarsest tile, so
// that a burst can be merged; after each burst the
// receiver drains its socket (TileExchange::receive, which sends the acks) until the burst's
// states are applied, and then the sender drains the acks, so deltas always have an
// acknowledged base. IMPORTANT: the bursts exist because Linux's default receive buffer holds
// only ~90 datagrams of 600 bytes and a frame is 128 or more; any state that still fails to
// arrive (within kNetworkPatienceMs of its burst) is counted in `lost`.
//
// Cases: raw (float64 x), raw_xv (float64 x and v, two datagrams a tile: what a peer would send
// if replicas carried v), quantised at each of `bits` with delta, zstd and coarse tiles, and
// quantised at 16 bits with delta off, with zstd off, and with merging off (the plan's tiles
// only, a datagram each). The raw encodings have no zstd (the codec compresses
// quantised bodies only): compress false.
//
// One JSON object per line:
//   case "bandwidth": bench "network", level, nodes, tiles, hz, seconds, frames, encoding ("raw",
//     "raw_xv", "quantised"), bits (null for raw), delta, compress, mbps, data_mbps, ack_mbps,
//     framing_mbps, counts, max_error, datagrams_per_frame, bytes_per_frame, key_frames,
//     deltas, raws, coarse, sent, applied, lost, meets_target, merge.
//     mbps: bytes on the wire per simulated second, in Mbit/s (1e6 bits), for the link between
//     the sender and its one receiving peer: every datagram's UDP payload plus 28 bytes of IPv4
//     and UDP header, data from sender to receiver and acks back both counted (`counts` says
//     so); data_mbps and ack_mbps are the two directions apart. framing_mbps: the part of mbps
//     that is per-datagram framing no encoding can shrink (28 IPv4+UDP, 40 packet header, 16
//     tag). datagrams_per_frame and bytes_per_frame: both directions, per frame.
//     max_error: the largest |replica x - sender x| over every node and frame, read after the
//     frame's last burst is received, divided by the rest surface's bounding-box diagonal (also
//     the quantisation's scale, so a quantised replica is within 2^-(bits+1) of it).
//     key_frames, deltas, raws: the data datagrams by kind; coarse: how many of them carried a
//     coarse tile. sent: plan tiles' states sent (a coarse datagram counts the tiles under it);
//     applied: the receiver's tilesApplied; lost = sent - applied (0 unless the loopback
//     dropped datagrams; then the line cannot meet the target).
//   case "bandwidth_target" (after them; network_session_bench.hpp's lines follow): mbps_target (2), max_error_target (1e-4), met, best (the
//     lowest-mbps line with lost 0 and both targets met: encoding, bits, delta, compress, mbps,
//     max_error; null if none), best_within_error (the same among lines meeting the error
//     target alone), raw_mbps, raw_xv_mbps, floor_mbps (the framing of one quantised datagram a
//     coarsest tile a frame, header and quantised prefix with no values at all, plus one ack
//     entry each: below this no encoding that sends the whole surface every frame can go),
//     coarsest_tiles (their count), plan_tile_floor_mbps (the same for a datagram per plan tile:
//     what sending the plan's tiles alone can never undercut), and the paper's
//     reference: paper_uncompressed_mbps 20 for paper_nodes ~10,000 (its "uncompressed" figure,
//     for comparison with raw and raw_xv).

#include <filesystem>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

namespace membrane::bench {

inline constexpr double kNetworkTargetMbps = 2.0;
inline constexpr double kNetworkTargetMaxError = 1e-4;  // of the bounding-box diagonal
inline constexpr int kNetworkBurstDatagrams = 32;        // datagrams sent between receives
inline constexpr int kNetworkPatienceMs = 200;           // a burst's wait for its last state
inline constexpr double kPaperUncompressedMbps = 20;     // the paper's figure, ~10K nodes
inline constexpr int kPaperNodes = 10000;

struct NetworkBenchOptions {
  std::filesystem::path scene = "scenes/poked-sphere.json";
  int level = 6;                             // the physics and network level, 4 .. 8
  double hz = 30;                            // replication rate, > 0
  double seconds = 2;                        // simulated time, > 0 (at least one frame)
  std::vector<int> bits{8, 10, 12, 14, 16, 20};  // each 1 .. 32, not empty
  // Which groups of lines to measure: "bandwidth" (with its target line), "coupling", "sleep"
  // (with its target line), "speedup"; each at most once, not empty.
  std::vector<std::string> cases{"bandwidth", "coupling", "sleep", "speedup"};
  bool wants(std::string_view group) const;
};

/// Writes the JSON lines to out (flushed per line) and progress to log. Returns 0: the lines
/// say whether the target was met. invalid_argument naming the option for a bad level, hz,
/// seconds or bits; the scene's and session's errors; runtime_error when the simulation stops
/// (a guard fired).
int runNetworkBench(const NetworkBenchOptions& options, std::ostream& out, std::ostream& log);

}  // namespace membrane::bench
