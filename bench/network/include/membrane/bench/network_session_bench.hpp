#pragma once
// bench/network (issue 11, section 5, bullets 2 to 4): whole peers on loopback. Each peer is a
// session::NetworkSession with its own UDP socket on 127.0.0.1; actors run in their own threads,
// a viewer in the calling one, as tests/unit/peer/session/network_session_test.cpp runs them.
// The scenes are built here (a sphere, damping 0.2, stiff off), not read from a file.
//
// One JSON object per line, bench "network":
//   case "coupling" (level kCouplingLevel, two actors and a viewer, the plan halves the tiles,
//     a poke on each side of the boundary between the actors): coupling, integrator,
//     replication_hz (null for lockstep: its ghosts go every step), paced (loose peers advance
//     to the wall clock's time since their start, as membrane-peer does; lockstep goes as fast
//     as its ghosts come), level, simulated_seconds, seconds (the wall time of the partitioned
//     run, until the slower actor reached the end), one_peer_seconds (the one-peer run over the
//     same pokes, as lockstep's or loose's reference advances), max_error (the largest |x|
//     difference over each actor's owned nodes at the end, m), relative_error (over the one-peer
//     run's largest |x|), largest_displacement (m). Lockstep with rk4 and symplectic_euler (max_error
//     is 0 to round-off), loose rkf45 at each of kLooseRatesHz, and loose rkf45 at 30 Hz over a
//     path of kPathDelay delay and kPathJitter jitter each way (delay_ms, jitter_ms; 0 on the others).
//     The paced (loose) runs hang on the scheduler, so each is run kCouplingRepetitions times,
//     interleaved over the rates, and its line gives the median max_error's run (repetitions;
//     max_errors lists them all); lockstep, deterministic, runs once (repetitions 1).
//   case "sleep" (options.level, one actor owning every tile and a viewer, one poke on one side,
//     loose rkf45, quantised 16 bits with delta and zstd at 30 Hz): sleep_threshold (m; 0 = off),
//     tiles_awake (NetworkStats::meanAwakeFraction), seconds (the actor's wall time, unpaced),
//     max_error (the largest |x| difference over every node against the run with sleeping off,
//     m), relative_error (over the bounding-box diagonal, the bandwidth lines' measure), mbps
//     (counted as the bandwidth lines count it: the actor's datagrams to the viewer and the
//     viewer's acks, each with 28 B of IPv4/UDP header, per simulated second, the final flush
//     included), tiles_fell_asleep, tiles_woke.
//   case "bandwidth_target_sleeping": mbps_target, max_error_target (of the diagonal), met, best
//     (the cheapest sleep line with mbps and relative_error within both; null if none),
//     off_mbps (the line with sleeping off).
//   case "speedup" (level kSpeedupLevel, two lockstep rk4 actors, no viewer, the plan gives
//     each actor half the rows of planning tiles, both roots: one range of node ids each; the
//     lockstep and loose runs and the STREAM ratio are measured kSpeedupRepetitions times,
//     interleaved, and each line gives the median run: repetitions, speedups and stream_ratios
//     list them all; steps_per_exchange: protocol::kLockstepStepsPerExchange): steps, seconds, one_peer_seconds (a simulator on the
//     whole surface, the same steps), speedup (one_peer_seconds / seconds), stream_one_thread_gbs
//     and stream_two_threads_gbs (bench/stream's triad, two copies at once summed),
//     stream_ratio, target (0.9 min(stream_ratio, 2)), met, lockstep_wait_seconds (the
//     actors' NetworkStats::lockstepWaitSeconds, the larger), lockstep_waits, send_seconds,
//     receive_seconds and step_seconds (where an actor's time went: sending its ghost tiles,
//     receiving the other's, its own steps; the larger of the two actors' each), datagrams_sent and
//     retransmissions (both actors' exchanges), send_errors (their sockets'), max_error.
//     Then the same with coupling "loose" (the paper's: ghosts from replication at
//     replication_hz 30, quantised 16 bits), unpaced, over simulated_seconds
//     kSpeedupLooseSeconds, the actors and the one peer both advancing in calls of one
//     replication period (the same steps): no lockstep fields; max_error over the owned nodes
//     against the one peer, relative_error over its largest |x|.

#include <chrono>
#include <iosfwd>

#include "membrane/bench/network_bench.hpp"

namespace membrane::bench {

inline constexpr int kCouplingLevel = 5;
inline constexpr double kLooseRatesHz[] = {30, 60, 120, 240};
inline constexpr std::chrono::milliseconds kPathDelay{50}, kPathJitter{20};  // the delayed loose line's path, each way
inline constexpr int kCouplingRepetitions = 3;  // each paced coupling line: the median of these
inline constexpr double kSleepThresholds[] = {0, 1e-6, 1e-5, 1e-4};
inline constexpr int kSpeedupLevel = 8;
inline constexpr int kSpeedupSteps = 60;
inline constexpr double kSpeedupLooseHz = 30;
inline constexpr double kSpeedupLooseSeconds = 0.5;  // simulated: about 240 rk4 steps at level 8
inline constexpr int kSpeedupRepetitions = 3;  // each speedup and the STREAM ratio: medians of these

/// Writes the coupling, sleep, bandwidth_target_sleeping and speedup lines. runtime_error when a
/// peer fails (a lockstep stall, a guard).
void runNetworkSessionBench(const NetworkBenchOptions& options, std::ostream& out, std::ostream& log);

}  // namespace membrane::bench
