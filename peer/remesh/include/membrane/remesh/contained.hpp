#pragma once
// Work run where it cannot take the program down (issue 14, "hostile mesh files"): Debian's
// assimp 5.2 aborts the process on some files (an ai_assert; its own glTF 1 output is one),
// and a reader may also hang or allocate without end. importMesh runs the reading in a child
// process (fork) with a memory limit; the parent waits with a deadline and gets back either
// the result, as bytes over a pipe, or the reason there is none.
//
// IMPORTANT: fork copies only the calling thread; call this before the caller starts threads
// of its own (the CLI, the bench and a session's scene loading all read first).

#include <cstddef>
#include <functional>
#include <string>
#include <variant>
#include <vector>

namespace membrane::remesh {

struct ChildLimits {
  double seconds = 120;            // wall clock, then SIGKILL
  std::size_t memoryBytes = 0;     // the child's address space (RLIMIT_AS); 0: none
};

/// Why a child gave no result: one line, e.g. "the reader crashed (signal 6, Aborted)".
struct ChildFailure {
  std::string reason;
};

/// Runs work() in a child process and returns the bytes it returned, or the one-line message
/// of the exception it threw (std::bad_alloc: "more than N MiB ..."), or a ChildFailure saying
/// it crashed, was killed or ran past the deadline. runtime_error if no child can be made.
std::variant<std::vector<char>, std::string, ChildFailure> runContained(const std::function<std::vector<char>()>& work, const ChildLimits& limits);

}  // namespace membrane::remesh
