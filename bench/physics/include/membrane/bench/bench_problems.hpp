#pragma once
// bench/physics: the problems the physics benchmarks share (work-precision, stability,
// speed), each a surface, a material, pokes, a start state, a duration and what its answer is
// checked against. Uses peer/physics (the model, the mode solver, the pokes) and
// odeint_peers.hpp for references without a closed form.
//
//   mode_l<L>     the unit sphere at level L (spherePositions), started at rest in its lowest
//                 l = 2 mode u (index kModeIndex of lowestModes: after the zero mode and the
//                 three l = 1 modes), scaled so that max |x| = 1. Without forces it stays in
//                 that mode: x(t) = a(t) u with a'' + (b / rho) a' + lambda a = 0, a(0) = 1 /
//                 max |u|, a'(0) = 0, solved in closed form (the exact reference). 1 s.
//                 The work-precision bench runs mode_l6 and mode_l7.
//   poked_blob    a non-spherical surface at level 6 (blobSurface: an ellipsoid 1.6 : 1 : 0.7
//                 with a smooth bump), at rest, poked with 1 N over a radius of 0.2 m from
//                 t = 0.05 s for 0.3 s; 0.6 s. Reference: odeint_rkf78 at abs = rel = 1e-12.
//                 poked_blob_l<L> is the same at level L (small ones for quick runs).
//
// The material is benchMaterial(): tension 1 N/m, density 1 kg/m^2, damping 0.05 N s/m^3 and
// no elastic foundation, so the zero mode (uniform inflation) is free: a net force moves the
// whole surface, which the reference follows like any other mode.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/physics/integrators.hpp"
#include "membrane/physics/membrane_model.hpp"
#include "membrane/protocol/poke.hpp"

namespace membrane::bench {

inline constexpr int kModeIndex = 4;                  // the lowest l = 2 mode
inline constexpr double kReferenceTolerance = 1e-12;  // abs = rel of the odeint_rkf78 reference
inline constexpr int kMinProblemLevel = 3;            // 130 nodes: coarser is no membrane worth timing
inline constexpr int kMaxProblemLevel = 9;            // 524,290 nodes

/// Tension 1 N/m, density 1 kg/m^2, damping 0.05 N s/m^3, foundation 0.
physics::Material benchMaterial();

/// The exact motion of a mode started at rest: x(t) = a(t) u (closed form of the damped
/// oscillator; under-, critically or over-damped).
struct ModeSolution {
  int index = kModeIndex;
  double lambda = 0;         // 1/s^2, of (K + F) u = lambda M u
  double dampingRate = 0;    // b / rho, 1/s
  double amplitude = 0;      // a(0) = 1 / max |u|
  double residual = 0;       // Modes::maxResidual of the solve
  std::vector<double> u;     // M-orthonormal

  double a(double t) const;
  double aDot(double t) const;
  /// x = a(t) u, v = a'(t) u; both of u's size.
  void at(double t, std::span<double> x, std::span<double> v) const;
};

struct BenchProblem {
  std::string name;
  std::string description;
  geometry::GridField rest;
  physics::Material material;
  std::vector<protocol::Poke> pokes;
  physics::State start;
  double duration = 0;                 // s, from start.t
  std::optional<ModeSolution> mode;    // the exact solution, for the mode problems

  int level() const { return rest.level(); }
  std::size_t nodes() const { return start.x.size(); }  // distinct nodes
};

/// The unit sphere at this level in its lowest l = 2 mode (above). invalid_argument for a level
/// outside kMinProblemLevel .. kMaxProblemLevel; runtime_error when the mode solver fails.
BenchProblem modeProblem(int level);

/// The ellipsoid with semi-axes 1.6, 1, 0.7 and a bump of 25% of the radius around the direction
/// (0.3, 1, 0.5) (Gaussian, width 0.5 on the unit sphere), on the grid of `level`: each node of
/// spherePositions(level) scaled; smooth and star-shaped, so no triangle degenerates.
geometry::GridField blobSurface(int level);

/// blobSurface(level) at rest, poked (above) on the face nearest the direction (1, 0.3, 0.4).
/// invalid_argument for a level outside kMinProblemLevel .. kMaxProblemLevel.
BenchProblem pokedBlobProblem(int level = 6);

/// By name: "mode_l<L>", "poked_blob" or "poked_blob_l<L>"; invalid_argument naming it otherwise.
BenchProblem benchProblem(std::string_view name);
/// Whether benchProblem knows the name (at a level in range), without building it.
bool isBenchProblem(std::string_view name);

/// The state at start.t + duration to measure errors against.
struct Reference {
  std::vector<double> x, v;
  std::string method;  // "exact_mode" or "odeint_rkf78"
  double tolerance = 0;  // abs = rel of odeint_rkf78; 0 when exact
  double seconds = 0;  // to compute it
  std::size_t steps = 0;
};

/// The exact mode solution where the problem has one, else odeint_rkf78 at abs = rel =
/// tolerance (kReferenceTolerance unless given).
Reference referenceSolution(const BenchProblem& problem, double tolerance = kReferenceTolerance);

}  // namespace membrane::bench
