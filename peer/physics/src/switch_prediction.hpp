#pragma once
// Internal: the stiffness switch's prediction of BDF2's steps from RKF45's states
// (Simulator::considerSwitch; the header of simulator.hpp says how it is used).
#include <span>

#include "membrane/physics/integrators.hpp"

namespace membrane::physics::detail {

struct StepPrediction {
  double bdf2 = 0;   // the step at which BDF2's local error would be 0.5 (of the tolerance)
  double euler = 0;  // the same for backward Euler, BDF2's first step after a start
};

// From divided differences of x over five states, oldest first and at distinct times (RMS over
// the nodes of x's and v's errors, each over the tolerance's scale at the newest state), of x
// alone, v = x' included:
//   backward Euler, h^2 |y''| / 2:           y'' / 2 = x[t0..t2] for x and 3 x[t0..t3] for v;
//   BDF2, (2/9) h^3 |y'''| = (4/3) h^3 d:    d = x[t0..t3] for x and 4 x[t0..t4] for v,
// with t0 the newest. The modes that bind RKF45's step (rates beyond 1/h) ring at the tolerance
// in v and in x only 1/|lambda| as much: v's own differences would measure that ringing, which
// BDF2 damps. Steps are capped at maxStep.
StepPrediction predictSteps(std::span<const State, 5> samples, const Tolerances& tolerances);

}  // namespace membrane::physics::detail
