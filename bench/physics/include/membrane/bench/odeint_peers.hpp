#pragma once
// bench/physics: Boost.Odeint's controlled explicit steppers on the membrane's equation of
// motion, the integrators a user would pick instead of ours (issue 4, work-precision), and its
// fixed-step steppers for second-order systems (issue 16, below).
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

/// Odeint's steppers for second-order systems, at fixed steps (issue 16 §1), in report order:
/// "odeint_velocity_verlet" (velocity_verlet, second order, one evaluation a step: it keeps the
/// last) and "odeint_mclachlan_sb3a" (symplectic_rkn_sb3a_mclachlan, fourth order, six
/// evaluations a step, of the position alone).
///
/// Damping, the way they can take it: neither has a velocity-dependent force that keeps its
/// order (velocity_verlet reads the old velocity with the new position; the symplectic
/// stepper's force sees the position only), so both integrate the undamped system the
/// membrane's damping turns into. B is proportional to M (a rate c = damping / density at
/// every node), so x = e^(-c t / 2) u gives u'' = -(M^-1 (K + F) - c^2 / 4) u + e^(c t / 2) M^-1 f
/// exactly: u and p = u' at the start from x and v, x and v back from them at the end. The
/// force's factor e^(c t / 2) is read at the time velocity_verlet passes, and for the
/// symplectic stepper (whose force has no time argument) at each stage's own time, the step's
/// start plus the stage's sum of position coefficients times dt.
std::span<const std::string_view> odeintFixedStepPeerNames();

/// The largest step at which the stepper stays bounded on the model's fastest mode of that
/// undamped system: 2 / omega for velocity_verlet, found for the other by one step of it on a
/// scalar oscillator (the step's 2x2 amplification matrix, spectral radius at most 1).
/// invalid_argument for an unknown name.
double odeintFixedStepStableStep(std::string_view name, const physics::MembraneModel& model);

/// Integrates from start to tEnd with steps of dt, the last step of each piece of held forces
/// shortened to end on it (a fresh stepper each piece). invalid_argument as runOdeintPeer for
/// bad input or a non-positive dt; runtime_error naming the time once the state stops being
/// finite.
OdeintRun runOdeintFixedStepPeer(std::string_view name, const physics::MembraneModel& model,
                                 const physics::PokeLoads& loads, const physics::State& start, double tEnd, double dt);

}  // namespace membrane::bench
