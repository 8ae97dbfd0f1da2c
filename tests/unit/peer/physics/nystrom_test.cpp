// stormer_verlet and nystrom4 (nystrom_integrators.cpp): both builds of their passes against
// each other and against the stencil's row, their orders under a load (the transformed load's
// factor read at each stage's time), the edge of their stability, the domain's rules and the
// energy they hand the guard.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "membrane/geometry/cpu.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/physics/integrators.hpp"
#include "nystrom_kernels.hpp"
#include "test_surfaces.hpp"

namespace membrane::physics {
namespace {

std::vector<double> randomVector(std::size_t n, std::mt19937& rng, double scale = 1.0) {
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<double> v(n);
  for (double& x : v) x = u(rng);
  return v;
}

// Every pass of both builds on the same inputs over ranges that start and end inside runs and
// across them: the same bits from both, the formulas of nystrom_kernels.hpp to rounding, and
// nothing written outside the ranges.
TEST(NystromKernels, BothBuildsAgreeBitForBitAndWithTheFormulas) {
  std::mt19937 rng(11);
  const MembraneModel model(test_surfaces::lumpySurface(5), {1.5, 0.8, 0.4, 0.7});
  const StiffnessStencil& K = model.stiffness();
  const std::size_t n = model.size();
  const std::vector<double> x = randomVector(n, rng), v = randomVector(n, rng), f = randomVector(n, rng),
                            y = randomVector(n, rng), k1 = randomVector(n, rng);
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  for (std::size_t begin = 0; begin < n;) {
    const std::size_t end = std::min(n, begin + 1 + std::size_t(rng() % 300));
    ranges.emplace_back(begin, end);
    begin = end + std::size_t(rng() % 5);
  }
  const double h = 3e-3;
  for (const bool loaded : {false, true}) {
    TransformedSystem s;
    s.inverseMass = model.inverseMass().data();
    s.f = loaded ? f.data() : nullptr;
    s.gamma = 0.5 * 0.4 / 0.8;
    s.q = s.gamma * s.gamma - 0.7 / 0.8;
    s.mass = model.mass().data();
    s.foundation = model.foundationDiagonal().data();
    auto A = [&](const std::vector<double>& u, std::size_t i, double tau) {
      const double load = loaded ? std::exp(s.gamma * tau) * f[i] : 0.0;
      return model.inverseMass()[i] * (load - K.row(i, u.data())) + s.q * u[i];
    };
    struct Outputs {
      std::vector<double> a, u, p, x, v1, un, k1, y2, y3, xo, vo, aEff, mx, mv, mp, mu;
      double e1 = 0, e2 = 0, e3 = 0, e4 = 0;
    };
    auto run = [&](const NystromKernels& k) {
      Outputs o;
      for (auto* w : {&o.a, &o.u, &o.p, &o.x, &o.k1, &o.y2, &o.y3, &o.xo, &o.vo, &o.aEff, &o.mx, &o.mv, &o.mu, &o.v1, &o.un}) w->assign(n, 42.0);
      for (const auto& [b, e] : ranges) o.e1 = k.acceleration(K, s, x.data(), 1.0, v.data(), o.a.data(), b, e, o.e1);
      for (const auto& [b, e] : ranges) k.verletDrift(s, h, x.data(), v.data(), o.a.data(), o.u.data(), o.p.data(), b, e);
      // The closing kick over y (a stage position with every node set), from the drift's p.
      std::vector<double> p = o.p;
      for (const auto& [b, e] : ranges) {
        o.e2 = k.verletClose(K, s, h, y.data(), p.data(), o.x.data(), o.v1.data(), o.un.data(), b, e, o.e2);
      }
      o.p = p;
      for (const auto& [b, e] : ranges) {
        o.e3 = k.nystromStage1(K, s, h, x.data(), v.data(), o.k1.data(), o.y2.data(), o.xo.data(), o.vo.data(), b, e, o.e3);
      }
      // Stages 2 and 3 over the given positions y (every neighbour set) with the given k1.
      for (const auto& [b, e] : ranges) k.nystromStage2(K, s, h, y.data(), k1.data(), o.y3.data(), o.xo.data(), o.vo.data(), b, e);
      for (const auto& [b, e] : ranges) k.nystromStage3(K, s, h, y.data(), o.xo.data(), o.vo.data(), b, e);
      // verlet4's passes over y as b, with k1 as the previous b and v as the kicks' p.
      for (const auto& [b, e] : ranges) k.modifiedForce(K, s, h, y.data(), 1.3, o.aEff.data(), b, e);
      o.mp = v;
      for (const auto& [b, e] : ranges) {
        o.e4 = k.modifiedClose(K, s, h, y.data(), k1.data(), 0.9, x.data(), o.mp.data(), o.mx.data(), o.mv.data(),
                               o.mu.data(), b, e, o.e4);
      }
      return o;
    };
    const Outputs base = run(baseline::nystromKernels());
    if (geometry::cpuHasAvx2()) {
      const Outputs wide = run(avx2::nystromKernels());
      EXPECT_EQ(wide.a, base.a);
      EXPECT_EQ(wide.u, base.u);
      EXPECT_EQ(wide.p, base.p);
      EXPECT_EQ(wide.x, base.x);
      EXPECT_EQ(wide.v1, base.v1);
      EXPECT_EQ(wide.un, base.un);
      EXPECT_EQ(wide.k1, base.k1);
      EXPECT_EQ(wide.y2, base.y2);
      EXPECT_EQ(wide.y3, base.y3);
      EXPECT_EQ(wide.xo, base.xo);
      EXPECT_EQ(wide.vo, base.vo);
      EXPECT_EQ(wide.e1, base.e1);
      EXPECT_EQ(wide.e2, base.e2);
      EXPECT_EQ(wide.e3, base.e3);
      EXPECT_EQ(wide.aEff, base.aEff);
      EXPECT_EQ(wide.mx, base.mx);
      EXPECT_EQ(wide.mv, base.mv);
      EXPECT_EQ(wide.mp, base.mp);
      EXPECT_EQ(wide.mu, base.mu);
      EXPECT_EQ(wide.e4, base.e4);
    }
    // The formulas, node by node, and the sentinels outside the ranges.
    const double E = std::exp(-s.gamma * h);
    double e1 = 0, e2 = 0;
    std::size_t next = 0;
    for (const auto& [b, e] : ranges) {
      for (; next < b; ++next) ASSERT_EQ(base.a[next], 42.0) << "node " << next << " is outside every range";
      for (std::size_t i = b; i < e; ++i, ++next) {
        const double scale = 1 + std::abs(A(x, i, 0)) + std::abs(A(y, i, h));
        const double a0 = A(x, i, 0), p = v[i] + s.gamma * x[i] + 0.5 * h * a0;
        ASSERT_NEAR(base.u[i], x[i] + h * p, 1e-13 * scale) << i;
        ASSERT_NEAR(base.a[i], a0, 1e-13 * scale) << i;
        const double closeA = A(y, i, h), x1 = E * y[i], v1 = E * (p + 0.5 * h * closeA) - s.gamma * x1;
        const double next = E * (p + h * closeA);
        ASSERT_NEAR(base.x[i], x1, 1e-13 * scale) << i;
        ASSERT_NEAR(base.v1[i], v1, 1e-13 * scale) << i;
        ASSERT_NEAR(base.p[i], next, 1e-13 * scale) << i;
        ASSERT_NEAR(base.un[i], x1 + h * next, 1e-13 * scale) << i;
        e1 += model.mass()[i] * v[i] * v[i] + x[i] * (K.row(i, x.data()) + model.foundationDiagonal()[i] * x[i]);
        e2 += model.mass()[i] * v1 * v1 + x1 * (E * K.row(i, y.data()) + model.foundationDiagonal()[i] * x1);
        // Nystrom: stage 1 from (x, v); stages 2 and 3 over y with the given k1.
        const double q0 = v[i] + s.gamma * x[i];
        ASSERT_NEAR(base.k1[i], a0, 1e-13 * scale) << i;
        ASSERT_NEAR(base.y2[i], x[i] + 0.5 * h * q0 + h * h / 8 * a0, 1e-13 * scale) << i;
        ASSERT_NEAR(base.y3[i] - 0.5 * h * h * A(y, i, 0.5 * h), x[i] + h * q0, 1e-12 * scale) << i;
        const double xo = E * (x[i] + h * q0 + h * h / 6 * (k1[i] + 2 * A(y, i, 0.5 * h)));
        ASSERT_NEAR(base.xo[i], xo, 1e-12 * scale) << i;
        const double vo = E * (q0 + h / 6 * a0 + 2 * h / 3 * A(y, i, 0.5 * h) + h / 6 * A(y, i, h)) - s.gamma * xo;
        ASSERT_NEAR(base.vo[i], vo, 1e-12 * scale) << i;
        // verlet4: u^(4) = A(y) without the load plus gamma^2 s M^-1 f.
        auto fourth = [&](double load) {
          const double g = loaded ? model.inverseMass()[i] * f[i] : 0.0;
          return -model.inverseMass()[i] * K.row(i, y.data()) + s.q * y[i] + s.gamma * s.gamma * load * g;
        };
        ASSERT_NEAR(base.aEff[i], y[i] + h * h / 12 * fourth(1.3), 1e-12 * scale) << i;
        const double load = std::exp(s.gamma * h), aE = y[i] + h * h / 12 * fourth(load);
        const double kicked = v[i] + 0.5 * h * aE;
        const double third = (y[i] - 0.9 * k1[i]) / h + 0.5 * h * fourth(load);
        ASSERT_NEAR(base.mx[i], E * x[i], 1e-12 * scale) << i;
        ASSERT_NEAR(base.mv[i], E * (kicked - h * h / 6 * third) - s.gamma * E * x[i], 1e-12 * scale) << i;
        ASSERT_NEAR(base.mp[i], E * (kicked + 0.5 * h * aE), 1e-12 * scale) << i;
        ASSERT_NEAR(base.mu[i], E * x[i] + h * E * (kicked + 0.5 * h * aE), 1e-12 * scale) << i;
      }
    }
    EXPECT_NEAR(base.e1, e1, 1e-12 * std::abs(e1));
    EXPECT_NEAR(base.e3, e1, 1e-12 * std::abs(e1));
    EXPECT_NEAR(base.e2, e2, 1e-12 * std::abs(e2));
  }
}

// A damped, founded sphere's discrete mode (K + F and M, dense: the foundation is in the
// stiffness matrix, so the modal frequency is w0 itself), for the tests under a load along it.
struct ModeUnderLoad {
  MembraneModel model{geometry::spherePositions(3), Material{2.0, 0.5, 0.6, 1.5}};
  Eigen::VectorXd u;
  double w0 = 0, zeta = 0;
  ModeUnderLoad() {
    const Eigen::MatrixXd K = Eigen::MatrixXd(model.stiffnessMatrix());
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(K.rows(), K.cols());
    for (Eigen::Index i = 0; i < M.rows(); ++i) M(i, i) = model.mass()[std::size_t(i)];
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> solver(K, M);
    u = solver.eigenvectors().col(7);
    w0 = std::sqrt(solver.eigenvalues()[7]);
    zeta = model.material().damping / (2 * model.material().density);
  }
};

// A discrete mode under a constant load along it, M-weighted (f = F M u): the modal amplitude
// solves a'' + 2 zeta a' + w0^2 a = F, a(0) = 1, a'(0) = 0, in closed form. The load enters the
// transformed system as e^(gamma tau) f, read at every stage's own time: a wrong time there
// costs the order.
double forcedAmplitude(double t, double zeta, double w0, double F) {
  const double w = std::sqrt(w0 * w0 - zeta * zeta), rest = F / (w0 * w0);
  return rest + (1 - rest) * std::exp(-zeta * t) * (std::cos(w * t) + zeta / w * std::sin(w * t));
}

struct ForcedCase {
  const char* method;
  double order;
};
class ForcedOrder : public ::testing::TestWithParam<ForcedCase> {};

TEST_P(ForcedOrder, HoldsUnderALoad) {
  const auto [method, order] = GetParam();
  const ModeUnderLoad m;
  const MembraneModel& model = m.model;
  const Eigen::VectorXd& u = m.u;
  const double w0 = m.w0, zeta = m.zeta;
  const double F = 3.0, T = 0.7 * 2 * std::numbers::pi / w0;
  std::vector<double> f(model.size());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = F * model.mass()[i] * u[Eigen::Index(i)];
  double previous = 0;
  for (const int steps : {64, 128, 256, 512}) {
    auto integrator = makeIntegrator(method);
    State s{std::vector<double>(u.data(), u.data() + u.size()), std::vector<double>(model.size(), 0.0), 0.0};
    for (int k = 0; k < steps; ++k) integrator->step(model, s, T / steps, f);
    const double a = forcedAmplitude(T, zeta, w0, F);
    double worst = 0;
    for (std::size_t i = 0; i < model.size(); ++i) worst = std::max(worst, std::abs(s.x[i] - a * u[Eigen::Index(i)]));
    const double e = worst / u.lpNorm<Eigen::Infinity>();
    if (previous > 0) {
      const double observed = std::log2(previous / e);
      std::printf("  %s, %d steps: error %.3e, observed order %.3f\n", method, steps, e, observed);
      EXPECT_NEAR(observed, order, 0.3) << method << " at " << steps << " steps";
    }
    previous = e;
  }
}

INSTANTIATE_TEST_SUITE_P(SecondOrderMethods, ForcedOrder,
                         ::testing::Values(ForcedCase{"stormer_verlet", 2.0}, ForcedCase{"verlet4", 4.0},
                                           ForcedCase{"nystrom4", 4.0}),
                         [](const auto& info) { return std::string(info.param.method); });

// The same mode under a pulse, on from 0.31 T to 0.63 T, stepped as the simulator steps: each
// step shortened to land on a change, forcesChanged() at each. The exact solution is the
// damped oscillator's, piece by piece. verlet4 starts afresh at each change of the forces and
// of the step, so it keeps its order only if those starts are fourth order and the velocity it
// hands out is: both x and v are checked, and the order is the least-squares slope over the
// step counts (where a change falls within a step moves the error a little, step to step).
TEST(SecondOrderMethods, KeepTheirOrderAcrossAPulse) {
  const ModeUnderLoad m;
  const MembraneModel& model = m.model;
  const Eigen::VectorXd& u = m.u;
  const double w0 = m.w0, zeta = m.zeta;
  const double F = 3.0, T = 0.7 * 2 * std::numbers::pi / w0, on = 0.31 * T, off = 0.63 * T;
  std::vector<double> f(model.size());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = F * model.mass()[i] * u[Eigen::Index(i)];
  // (a, v) of the modal amplitude after t under the constant load Fe.
  auto piece = [&](double& a, double& v, double t, double Fe) {
    const double w = std::sqrt(w0 * w0 - zeta * zeta), rest = Fe / (w0 * w0), A = a - rest, B = (v + zeta * A) / w;
    const double decay = std::exp(-zeta * t), c = std::cos(w * t), s = std::sin(w * t);
    a = rest + decay * (A * c + B * s);
    v = decay * ((w * B - zeta * A) * c - (zeta * B + w * A) * s);
  };
  double aT = 1, vT = 0;
  piece(aT, vT, on, 0);
  piece(aT, vT, off - on, F);
  piece(aT, vT, T - off, 0);
  for (const auto& [method, order] : {std::pair{"stormer_verlet", 2.0}, {"verlet4", 4.0}, {"nystrom4", 4.0}}) {
    std::vector<double> logSteps, logX, logV;
    for (const int steps : {80, 160, 320, 640}) {
      auto integrator = makeIntegrator(method);
      State s{std::vector<double>(u.data(), u.data() + u.size()), std::vector<double>(model.size(), 0.0), 0.0}, next;
      const double h = T / steps;
      bool loaded = false;
      while (T - s.t > 1e-13) {
        const bool inside = s.t >= on - 1e-13 && s.t < off - 1e-13;
        if (inside != loaded) {
          integrator->forcesChanged();
          loaded = inside;
        }
        const double end = s.t < on - 1e-13 ? on : s.t < off - 1e-13 ? off : T;
        const double step = end - s.t <= 1.01 * h ? end - s.t : h;
        integrator->attempt(model, s, next, step, loaded ? std::span<const double>(f) : std::span<const double>());
        std::swap(s, next);
      }
      double ex = 0, ev = 0;
      for (std::size_t i = 0; i < model.size(); ++i) {
        ex = std::max(ex, std::abs(s.x[i] - aT * u[Eigen::Index(i)]));
        ev = std::max(ev, std::abs(s.v[i] - vT * u[Eigen::Index(i)]));
      }
      const double scale = u.lpNorm<Eigen::Infinity>();
      std::printf("  %s, %d steps: x error %.3e, v error %.3e\n", method, steps, ex / scale, ev / scale);
      logSteps.push_back(std::log(h));
      logX.push_back(std::log(ex / scale));
      logV.push_back(std::log(ev / scale));
    }
    auto slope = [&](const std::vector<double>& y) {
      double mx = 0, my = 0;
      for (std::size_t k = 0; k < y.size(); ++k) mx += logSteps[k] / double(y.size()), my += y[k] / double(y.size());
      double sxy = 0, sxx = 0;
      for (std::size_t k = 0; k < y.size(); ++k) sxy += (logSteps[k] - mx) * (y[k] - my), sxx += (logSteps[k] - mx) * (logSteps[k] - mx);
      return sxy / sxx;
    };
    std::printf("  %s: order %.2f in x, %.2f in v\n", method, slope(logX), slope(logV));
    EXPECT_NEAR(slope(logX), order, 0.3) << method;
    EXPECT_NEAR(slope(logV), order, 0.3) << method;
  }
}

// stableStep is the edge: just inside it a random state stays bounded for 3,000 steps, just
// outside it (w_max carries 2% of slack, so 1.05 is past the true edge) the highest mode grows.
TEST(SecondOrderMethods, StableStepIsTheEdge) {
  std::mt19937 rng(5);
  const MembraneModel model(test_surfaces::lumpySurface(4), {1.0, 1.0, 0.0, 0.0});
  for (const char* method : {"stormer_verlet", "verlet4", "nystrom4"}) {
    const double limit = makeIntegrator(method)->stableStep(model.spectrum());
    for (const double factor : {0.97, 1.05}) {
      auto integrator = makeIntegrator(method);
      State s{randomVector(model.size(), rng), std::vector<double>(model.size(), 0.0), 0.0};
      const double e0 = model.energy(s.x, s.v);
      for (int k = 0; k < 3000; ++k) integrator->step(model, s, factor * limit);
      const double growth = model.energy(s.x, s.v) / e0;
      std::printf("  %s at %.2f of its limit %.4e s: energy x %.3e over 3,000 steps\n", method, factor, limit, growth);
      if (factor < 1) EXPECT_LT(growth, 2.0) << method;
      else EXPECT_FALSE(growth < 1e3) << method << ": " << growth;  // overflowed (NaN) counts as grown
    }
  }
}

// On a partial domain with interface damping: nothing outside it is written, nothing beyond its
// halo is read (NaN there changes nothing), and the energy handed to the guard is the domain's
// share of the start state's, first step and cached alike.
TEST(SecondOrderMethods, KeepToTheDomainAndHandTheGuardTheStartEnergy) {
  std::mt19937 rng(9);
  MembraneModel model(test_surfaces::lumpySurface(4), {1.0, 1.0, 0.3, 0.2});
  const std::size_t n = model.size();
  std::vector<std::uint32_t> nodes;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (i % 700 < 400) nodes.push_back(i);
  }
  model.setDomain(NodeDomain::of(nodes));
  // Loose coupling's interface damping on the nodes that read a ghost: decayed after each step,
  // with the next kick and the energy following.
  model.setInterfaceDelay(0.02);
  ASSERT_FALSE(model.interfaceDamping().empty());
  const std::vector<double> f = randomVector(n, rng, 0.01);
  for (const char* method : {"stormer_verlet", "verlet4", "nystrom4"}) {
    State clean{randomVector(n, rng, 0.1), randomVector(n, rng, 0.1), 0.0};
    State poisoned = clean;
    std::vector<bool> read(n, false);
    model.domain().forEachRange([&](std::size_t b, std::size_t e) { std::fill(read.begin() + b, read.begin() + e, true); });
    model.halo().forEachRange([&](std::size_t b, std::size_t e) { std::fill(read.begin() + b, read.begin() + e, true); });
    for (std::size_t i = 0; i < n; ++i) {
      if (!read[i]) poisoned.x[i] = poisoned.v[i] = std::numeric_limits<double>::quiet_NaN();
    }
    auto a = makeIntegrator(method), b = makeIntegrator(method);
    State toA{std::vector<double>(n, 42.0), std::vector<double>(n, 42.0), 0}, toB = toA;
    for (int k = 0; k < 3; ++k) {
      const double dt = 0.5 * a->stableStep(model.spectrum());
      const StepResult ra = a->attempt(model, clean, toA, dt, f);
      const StepResult rb = b->attempt(model, poisoned, toB, dt, f);
      EXPECT_NEAR(ra.startEnergy, model.domainEnergy(clean.x, clean.v), 1e-12 * model.domainEnergy(clean.x, clean.v))
          << method << " step " << k;
      EXPECT_EQ(ra.startEnergy, rb.startEnergy) << method;
      for (std::size_t i = 0; i < n; ++i) {
        if (model.domain().contains(std::uint32_t(i))) {
          ASSERT_EQ(toA.x[i], toB.x[i]) << method << " node " << i;
          ASSERT_EQ(toA.v[i], toB.v[i]) << method << " node " << i;
          ASSERT_TRUE(std::isfinite(toA.x[i]));
        } else if (k == 0) {
          ASSERT_EQ(toA.x[i], 42.0) << method << " wrote node " << i << " outside its domain";
          ASSERT_EQ(toA.v[i], 42.0) << method << " wrote node " << i << " outside its domain";
        }
      }
      // The next step from this one's result, as the simulator swaps its buffers.
      for (std::size_t i = 0; i < n; ++i) {
        if (!model.domain().contains(std::uint32_t(i))) {
          toA.x[i] = clean.x[i];
          toA.v[i] = clean.v[i];
          toB.x[i] = poisoned.x[i];
          toB.v[i] = poisoned.v[i];
        }
      }
      std::swap(clean, toA);
      std::swap(poisoned, toB);
    }
  }
}

}  // namespace
}  // namespace membrane::physics
