#pragma once
// The exit statuses of membrane's commands.

namespace membrane::cli {

/// 0 success, 1 failure while running, 2 bad usage or bad input.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

}  // namespace membrane::cli
