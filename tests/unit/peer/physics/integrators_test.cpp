// Integrators against the exact evolution of a discrete mode: an eigenvector of
// K u = lambda M u evolves as a damped oscillator a'' + (b/rho) a' + (lambda + k_f/rho) a = 0,
// known in closed form, so the error measured is the integrator's alone.
#include "membrane/physics/integrators.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "membrane/geometry/sphere.hpp"

namespace membrane::physics {
namespace {

struct Mode {
  Eigen::VectorXd u;  // M-normalised
  double lambda;
};

// Dense generalised eigenproblem: small grids only (an independent route from the stencil).
Mode discreteMode(const geometry::GridField& surface, const Material& m, int index) {
  const Eigen::MatrixXd K = Eigen::MatrixXd(assembleStiffness(surface, m.tension));
  const auto area = lumpedMass(surface, 1.0);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(K.rows(), K.cols());
  for (Eigen::Index i = 0; i < M.rows(); ++i) M(i, i) = m.density * area[std::size_t(i)];
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(K, M);
  return {solver.eigenvectors().col(index), solver.eigenvalues()[index]};
}

// a(t) with a(0) = 1, a'(0) = 0 for a'' + 2 zeta a' + w0^2 a = 0 (underdamped).
double amplitude(double t, double zeta, double w0) {
  const double w = std::sqrt(w0 * w0 - zeta * zeta);
  return std::exp(-zeta * t) * (std::cos(w * t) + zeta / w * std::sin(w * t));
}

double errorAt(const std::string& method, const MembraneModel& model, const Mode& mode, double T, int steps, double zeta, double w0) {
  State s{std::vector<double>(mode.u.data(), mode.u.data() + mode.u.size()), std::vector<double>(model.size(), 0.0), 0.0};
  auto integrator = makeIntegrator(method);
  for (int k = 0; k < steps; ++k) integrator->step(model, s, T / steps);
  const double a = amplitude(T, zeta, w0);
  double worst = 0;
  for (std::size_t i = 0; i < model.size(); ++i) worst = std::max(worst, std::abs(s.x[i] - a * mode.u[Eigen::Index(i)]));
  return worst / mode.u.lpNorm<Eigen::Infinity>();
}

struct OrderCase {
  const char* method;
  double order;
  int firstSteps;  // past the pre-asymptotic range of the method
};
class ObservedOrder : public ::testing::TestWithParam<OrderCase> {};

TEST_P(ObservedOrder, MatchesTheory) {
  const auto [method, order, firstSteps] = GetParam();
  const Material material{2.0, 0.5, 0.3, 1.5};  // tension, density, damping, foundation
  const geometry::GridField sphere = geometry::spherePositions(3);
  const MembraneModel model(sphere, material);
  const Mode mode = discreteMode(sphere, material, 6);  // an l = 2 mode
  const double zeta = material.damping / (2 * material.density);
  const double w0 = std::sqrt(mode.lambda + material.foundation / material.density);
  // 0.7 of a period: not a whole one, where a phase error can cancel and fake a higher order.
  const double T = 0.7 * 2.0 * std::numbers::pi / w0;
  double previous = 0;
  std::printf("%s: lambda %.5f, T = %.4f s\n", method, mode.lambda, T);
  for (const int steps : {firstSteps, 2 * firstSteps, 4 * firstSteps, 8 * firstSteps}) {
    const double e = errorAt(method, model, mode, T, steps, zeta, w0);
    if (previous > 0) {
      const double observed = std::log2(previous / e);
      std::printf("  %4d steps: error %.3e, observed order %.3f\n", steps, e, observed);
      EXPECT_NEAR(observed, order, 0.3) << method << " at " << steps << " steps";
    } else {
      std::printf("  %4d steps: error %.3e\n", steps, e);
    }
    previous = e;
  }
}

INSTANTIATE_TEST_SUITE_P(FixedStep, ObservedOrder,
                         ::testing::Values(OrderCase{"rk4", 4.0, 128}, OrderCase{"symplectic_euler", 1.0, 1024},
                                           OrderCase{"stormer_verlet", 2.0, 128}, OrderCase{"verlet4", 4.0, 128},
                                           OrderCase{"nystrom4", 4.0, 128},
                                           OrderCase{"implicit_euler", 1.0, 1024}, OrderCase{"implicit_trapezoid", 2.0, 128}),
                         [](const auto& info) { return std::string(info.param.method); });

// RKF45 propagates its 4th-order solution and controls the 5th-order difference: steps scale
// as tol^(1/5), so the global error of the 4th-order solution scales as tol^(4/5); RKF54
// propagates the 5th-order one, whose error scales as tol^(5/5).
struct ToleranceCase {
  const char* method;
  double exponent;
};
class ErrorAgainstTolerance : public ::testing::TestWithParam<ToleranceCase> {};

TEST_P(ErrorAgainstTolerance, FollowsTheOrder) {
  const auto [method, expected] = GetParam();
  const Material material{2.0, 0.5, 0.3, 1.5};
  const geometry::GridField sphere = geometry::spherePositions(3);
  const MembraneModel model(sphere, material);
  const Mode mode = discreteMode(sphere, material, 6);
  const double zeta = material.damping / (2 * material.density);
  const double w0 = std::sqrt(mode.lambda + material.foundation / material.density);
  const double T = 0.7 * 2.0 * std::numbers::pi / w0;
  std::vector<double> errors;
  for (const double tol : {1e-6, 1e-8, 1e-10, 1e-12}) {
    Tolerances tolerances;
    tolerances.absolute = tolerances.relative = tol;
    auto integrator = makeIntegrator(method, tolerances);
    State s{std::vector<double>(mode.u.data(), mode.u.data() + mode.u.size()), std::vector<double>(model.size(), 0.0), 0.0};
    State next;
    double dt = 1e-3;
    int accepted = 0, rejected = 0;
    while (T - s.t > 1e-14) {
      const double h = std::min(dt, T - s.t);
      const StepResult r = integrator->attempt(model, s, next, h, {});
      dt = r.nextDt;
      if (r.accepted) {
        std::swap(s, next);
        ++accepted;
      } else {
        ++rejected;
      }
    }
    const double a = amplitude(T, zeta, w0);
    double worst = 0;
    for (std::size_t i = 0; i < model.size(); ++i) worst = std::max(worst, std::abs(s.x[i] - a * mode.u[Eigen::Index(i)]));
    errors.push_back(worst / mode.u.lpNorm<Eigen::Infinity>());
    std::printf("  tolerance %.0e: error %.3e, %d steps, %d rejected\n", tol, errors.back(), accepted, rejected);
  }
  for (std::size_t k = 1; k < errors.size(); ++k) {
    const double exponent = std::log(errors[k - 1] / errors[k]) / std::log(100.0);
    std::printf("  %s: error ~ tolerance^%.3f\n", method, exponent);
    EXPECT_NEAR(exponent, expected, 0.2) << k;  // short runs: a little above the asymptotic order
  }
}

INSTANTIATE_TEST_SUITE_P(Adaptive, ErrorAgainstTolerance,
                         ::testing::Values(ToleranceCase{"rkf45", 0.8}, ToleranceCase{"rkf54", 1.0}, ToleranceCase{"dopri5", 1.0}),
                         [](const auto& info) { return std::string(info.param.method); });

TEST(MembraneModel, UndampedEnergyStaysBoundedUnderSymplecticEuler) {
  const geometry::GridField sphere = geometry::spherePositions(3);
  const MembraneModel model(sphere, {1.0, 1.0, 0.0, 0.5});
  const Mode mode = discreteMode(sphere, {1.0, 1.0, 0.0, 0.5}, 10);
  State s{std::vector<double>(mode.u.data(), mode.u.data() + mode.u.size()), std::vector<double>(model.size(), 0.0), 0.0};
  const double e0 = model.energy(s.x, s.v);
  auto integrator = makeIntegrator("symplectic_euler");
  double lo = e0, hi = e0;
  for (int k = 0; k < 20000; ++k) {
    integrator->step(model, s, 0.01);
    const double e = model.energy(s.x, s.v);
    lo = std::min(lo, e);
    hi = std::max(hi, e);
  }
  // A symplectic method keeps a modified energy: the oscillation stays within a few percent
  // at this step, with no drift over 20,000 steps.
  EXPECT_LT((hi - lo) / e0, 0.1);
  EXPECT_EQ(integrator->rhsEvaluations(), 20000u);
}

TEST(MembraneModel, RejectsBadMaterialAndNames) {
  const geometry::GridField sphere = geometry::spherePositions(2);
  EXPECT_THROW(MembraneModel(sphere, {0.0, 1.0, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(MembraneModel(sphere, {1.0, -1.0, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(MembraneModel(sphere, {1.0, 1.0, -0.1, 0.0}), std::invalid_argument);
  EXPECT_THROW(makeIntegrator("rk5"), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::physics
