#pragma once
// bench/physics: Boost.Odeint's controlled explicit steppers on the membrane's equation of
// motion, the integrators a user would pick instead of ours (issue 4, work-precision).
//
// The state is y = (x, v) in one std::vector<double> (x first, then v), and the right-hand
// side y' = (v, MembraneModel::acceleration(x, v, f)), counted per call. Each stepper is
// Odeint's controlled_runge_kutta as make_controlled(abs, rel, maxStep, stepper) builds it:
// the default error checker (max over components of err / (abs + rel (|y| + dt |y'|))) and
// step adjuster, driven by try_step, so accepted and rejected steps are both counted.
//
// Forces are the pokes' square pulses: the run is cut at every PokeLoads::nextChange, the
// forces are held over each piece, the last step of a piece is shortened to end on it (as
// integrate_adaptive does), and a fresh stepper starts each piece (dopri5 keeps its last
// derivative, first same as last, which is stale once the force changes). The simulator does
// the same with ours.

#include <cstddef>
#include <span>
#include <string_view>
#include <vector>

#include "membrane/physics/integrators.hpp"
#include "membrane/physics/membrane_model.hpp"
#include "membrane/physics/poke_loads.hpp"

namespace membrane::bench {

/// "odeint_rkf78" (runge_kutta_fehlberg78, 13 evaluations a try), "odeint_dopri5"
/// (runge_kutta_dopri5, 6 a try: first same as last), "odeint_cash_karp54"
/// (runge_kutta_cash_karp54, 6 a try), in the order reports list them.
std::span<const std::string_view> odeintPeerNames();

struct OdeintRun {
  std::vector<double> x, v;  // at tEnd
  std::size_t acceptedSteps = 0;
  std::size_t rejectedSteps = 0;
  std::size_t rhsEvaluations = 0;
  double seconds = 0;  // the integration alone (not the model or the loads)
};

/// Integrates from start (its t, x, v) to tEnd with the named stepper, absolute and relative
/// tolerances from tolerances, its maxStep as Odeint's max_dt, firstStep the first try (capped
/// by maxStep). invalid_argument naming the value for an unknown name, a state of the wrong
/// size, tEnd < start.t or non-positive tolerances or steps; runtime_error when a step would
/// fall below tolerances.minStep or the state stops being finite (naming the time).
OdeintRun runOdeintPeer(std::string_view name, const physics::MembraneModel& model, const physics::PokeLoads& loads,
                        const physics::State& start, double tEnd, const physics::Tolerances& tolerances,
                        double firstStep);

}  // namespace membrane::bench
