// The body of nystrom_kernels.hpp's passes, in the namespace MEMBRANE_KERNEL_NAMESPACE (one
// build a file: nystrom_kernels_baseline.cpp, nystrom_kernels_avx2.cpp). Each sweep computes
// (K u)_i for a chunk of one run into a buffer that stays in L1, then finishes the chunk's
// nodes from it in a second loop over the same indices: both loops vectorise, and the stage's
// vectors are read and written once. Pointers are restrict parameters, as in the sweep.
#include <algorithm>
#include <cmath>

#include "nystrom_kernels.hpp"

namespace membrane::physics::MEMBRANE_KERNEL_NAMESPACE {
namespace {

constexpr std::size_t kChunk = 256;

// (K u)_i = sum_k w_k (u_k - u_i), StiffnessStencil::row's terms in its order.
void stiffness(std::size_t count, const double* __restrict u, const double* __restrict u0, const double* __restrict u1,
               const double* __restrict u2, const double* __restrict u3, const double* __restrict u4,
               const double* __restrict u5, const double* __restrict w0, const double* __restrict w1,
               const double* __restrict w2, const double* __restrict w3, const double* __restrict w4,
               const double* __restrict w5, double* __restrict Ku) {
  for (std::size_t i = 0; i < count; ++i) {
    const double ui = u[i];
    double sum = 0;
    sum += w0[i] * (u0[i] - ui);
    sum += w1[i] * (u1[i] - ui);
    sum += w2[i] * (u2[i] - ui);
    sum += w3[i] * (u3[i] - ui);
    sum += w4[i] * (u4[i] - ui);
    sum += w5[i] * (u5[i] - ui);
    Ku[i] = sum;
  }
}

// Calls finish(start, count, Ku) for consecutive chunks of the runs within [begin, end), Ku
// holding (K u) of nodes start .. start + count.
template <class Finish>
void forEachChunk(const StiffnessStencil& K, const double* u, std::size_t begin, std::size_t end, Finish&& finish) {
  double Ku[kChunk];
  K.forEachRun(begin, end, [&](std::size_t from, std::size_t to, const std::array<std::int32_t, 6>& o) {
    for (std::size_t start = from; start < to; start += kChunk) {
      const std::size_t count = std::min(to, start + kChunk) - start;
      const std::ptrdiff_t i0 = std::ptrdiff_t(start);
      stiffness(count, u + i0, u + (i0 + o[0]), u + (i0 + o[1]), u + (i0 + o[2]), u + (i0 + o[3]), u + (i0 + o[4]),
                u + (i0 + o[5]), K.weightColumn(0) + i0, K.weightColumn(1) + i0, K.weightColumn(2) + i0,
                K.weightColumn(3) + i0, K.weightColumn(4) + i0, K.weightColumn(5) + i0, Ku);
      finish(start, count, Ku);
    }
  });
}

// A(u) = M^-1 (s f - K u) + q u at one node; without the load, f is not read.
template <bool Loaded>
double transformed(double inverseMass, const double* f, std::size_t i, double s, double Ku, double q, double u) {
  if constexpr (Loaded) {
    return inverseMass * (s * f[i] - Ku) + q * u;
  } else {
    return -inverseMass * Ku + q * u;
  }
}

// One of a chunk function's four builds: with or without the load, with or without the energy
// (template parameters, so that each loop is straight-line code the vectoriser takes).
template <auto LoadedEnergy, auto Loaded, auto Energy, auto Neither>
auto pick(const void* load, bool energy) {
  return load ? (energy ? LoadedEnergy : Loaded) : (energy ? Energy : Neither);
}

// e plus the chunk's terms of twice the energy (a buffer: the vectorised loop cannot carry the
// sum), in four running sums: one ordered sum a node would cost these one-sweep steps as much
// as the sweep (an add's latency a node). The chunks are added in order, so a domain's sum is
// the same whatever the build; it differs from MembraneModel::energy's in rounding only.
double addEnergy(double e, const double* terms, std::size_t count) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  std::size_t i = 0;
  for (; i + 4 <= count; i += 4) {
    s0 += terms[i];
    s1 += terms[i + 1];
    s2 += terms[i + 2];
    s3 += terms[i + 3];
  }
  for (; i < count; ++i) s0 += terms[i];
  return e + ((s0 + s1) + (s2 + s3));
}

template <bool Loaded, bool Energy>
void accelerationChunk(std::size_t count, const double* __restrict Ku, const double* __restrict y,
                       const double* __restrict v, const double* __restrict inverseMass, const double* __restrict f,
                       double load, double q, double* __restrict a, const double* __restrict mass,
                       const double* __restrict foundation, double* __restrict terms) {
  for (std::size_t i = 0; i < count; ++i) {
    a[i] = transformed<Loaded>(inverseMass[i], f, i, load, Ku[i], q, y[i]);
    if constexpr (Energy) terms[i] = mass[i] * v[i] * v[i] + y[i] * (Ku[i] + foundation[i] * y[i]);
  }
}

double acceleration(const StiffnessStencil& K, const TransformedSystem& s, const double* y, double load,
                    const double* v, double* a, std::size_t begin, std::size_t end, double e) {
  double terms[kChunk];
  const bool energy = s.mass && v;
  forEachChunk(K, y, begin, end, [&](std::size_t start, std::size_t count, const double* Ku) {
    const auto chunk = pick<accelerationChunk<true, true>, accelerationChunk<true, false>, accelerationChunk<false, true>,
                            accelerationChunk<false, false>>(s.f, energy);
    const std::size_t i = start;
    chunk(count, Ku, y + i, energy ? v + i : nullptr, s.inverseMass + i, s.f ? s.f + i : nullptr, load, s.q, a + i,
          energy ? s.mass + i : nullptr, energy ? s.foundation + i : nullptr, terms);
    if (energy) e = addEnergy(e, terms, count);
  });
  return e;
}

template <bool Loaded>
void modifiedChunk(std::size_t count, const double* __restrict Kb, const double* __restrict b,
                   const double* __restrict inverseMass, const double* __restrict f, double load, double q,
                   double gamma, double h, double* __restrict aEff) {
  const double twelfth = h * h / 12, loadRate = gamma * gamma * load;
  for (std::size_t i = 0; i < count; ++i) {
    // u^(4) = L(b) + gamma^2 s M^-1 f at the node.
    const double fourth = transformed<Loaded>(inverseMass[i], f, i, loadRate, Kb[i], q, b[i]);
    aEff[i] = b[i] + twelfth * fourth;
  }
}

void modifiedForce(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* b, double load,
                   double* aEff, std::size_t begin, std::size_t end) {
  forEachChunk(K, b, begin, end, [&](std::size_t start, std::size_t count, const double* Kb) {
    const auto chunk = s.f ? modifiedChunk<true> : modifiedChunk<false>;
    const std::size_t i = start;
    chunk(count, Kb, b + i, s.inverseMass + i, s.f ? s.f + i : nullptr, load, s.q, s.gamma, h, aEff + i);
  });
}

template <bool Loaded, bool Energy>
void modifiedCloseChunk(std::size_t count, const double* __restrict Kb, const double* __restrict b,
                        const double* __restrict bPrev, double prevScale, const double* __restrict u,
                        double* __restrict p, double* __restrict x, double* __restrict v, double* __restrict uNext,
                        const double* __restrict inverseMass, const double* __restrict f, double load, double q,
                        double gamma, double h, double shrink, const double* __restrict mass,
                        const double* __restrict foundation, double* __restrict terms) {
  const double half = 0.5 * h, twelfth = h * h / 12, sixth = h * h / 6, loadRate = gamma * gamma * load;
  const double slope = 1 / h;
  for (std::size_t i = 0; i < count; ++i) {
    const double fourth = transformed<Loaded>(inverseMass[i], f, i, loadRate, Kb[i], q, b[i]);
    const double A = b[i] + twelfth * fourth;
    const double kicked = p[i] + half * A;
    const double third = slope * (b[i] - prevScale * bPrev[i]) + half * fourth;
    const double xi = shrink * u[i];
    const double vi = shrink * (kicked - sixth * third) - gamma * xi;
    const double next = shrink * (kicked + half * A);
    x[i] = xi;
    v[i] = vi;
    p[i] = next;
    uNext[i] = xi + h * next;
    if constexpr (Energy) {
      // K u, read back from b = M^-1 (s f - K u) + q u.
      double Ku = mass[i] * (q * u[i] - b[i]);
      if constexpr (Loaded) Ku += load * f[i];
      terms[i] = mass[i] * vi * vi + xi * (shrink * Ku + foundation[i] * xi);
    }
  }
}

double modifiedClose(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* b,
                     const double* bPrev, double prevScale, const double* u, double* p, double* x, double* v,
                     double* uNext, std::size_t begin, std::size_t end, double e) {
  const double load = std::exp(s.gamma * h), shrink = std::exp(-s.gamma * h);
  double terms[kChunk];
  forEachChunk(K, b, begin, end, [&](std::size_t start, std::size_t count, const double* Kb) {
    const auto chunk = pick<modifiedCloseChunk<true, true>, modifiedCloseChunk<true, false>, modifiedCloseChunk<false, true>,
                            modifiedCloseChunk<false, false>>(s.f, s.mass);
    const std::size_t i = start;
    chunk(count, Kb, b + i, bPrev + i, prevScale, u + i, p + i, x + i, v + i, uNext + i, s.inverseMass + i,
          s.f ? s.f + i : nullptr, load, s.q, s.gamma, h, shrink, s.mass ? s.mass + i : nullptr,
          s.foundation ? s.foundation + i : nullptr, terms);
    if (s.mass) e = addEnergy(e, terms, count);
  });
  return e;
}

void driftRange(std::size_t count, double gamma, double h, const double* __restrict x, const double* __restrict v,
                const double* __restrict a, double* __restrict u, double* __restrict p) {
  const double half = 0.5 * h;
  for (std::size_t i = 0; i < count; ++i) {
    const double pi = v[i] + gamma * x[i] + half * a[i];
    p[i] = pi;
    u[i] = x[i] + h * pi;
  }
}

void verletDrift(const TransformedSystem& s, double h, const double* x, const double* v, const double* a, double* u,
                 double* p, std::size_t begin, std::size_t end) {
  driftRange(end - begin, s.gamma, h, x + begin, v + begin, a + begin, u + begin, p + begin);
}

template <bool Loaded, bool Energy>
void closeChunk(std::size_t count, const double* __restrict Ku, const double* __restrict u, double* __restrict p,
                double* __restrict x, double* __restrict v, double* __restrict uNext,
                const double* __restrict inverseMass, const double* __restrict f, double load, double q, double gamma,
                double h, double shrink, const double* __restrict mass, const double* __restrict foundation,
                double* __restrict terms) {
  const double half = 0.5 * h;
  for (std::size_t i = 0; i < count; ++i) {
    const double A = transformed<Loaded>(inverseMass[i], f, i, load, Ku[i], q, u[i]);
    const double kicked = p[i] + half * A;
    const double xi = shrink * u[i];
    const double vi = shrink * kicked - gamma * xi;
    const double next = shrink * (kicked + half * A);
    x[i] = xi;
    v[i] = vi;
    p[i] = next;
    uNext[i] = xi + h * next;
    if constexpr (Energy) terms[i] = mass[i] * vi * vi + xi * (shrink * Ku[i] + foundation[i] * xi);
  }
}

double verletClose(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* u, double* p,
                   double* x, double* v, double* uNext, std::size_t begin, std::size_t end, double e) {
  const double load = std::exp(s.gamma * h), shrink = std::exp(-s.gamma * h);
  double terms[kChunk];
  forEachChunk(K, u, begin, end, [&](std::size_t start, std::size_t count, const double* Ku) {
    const auto chunk =
        pick<closeChunk<true, true>, closeChunk<true, false>, closeChunk<false, true>, closeChunk<false, false>>(s.f, s.mass);
    const std::size_t i = start;
    chunk(count, Ku, u + i, p + i, x + i, v + i, uNext + i, s.inverseMass + i, s.f ? s.f + i : nullptr, load, s.q,
          s.gamma, h, shrink, s.mass ? s.mass + i : nullptr, s.foundation ? s.foundation + i : nullptr, terms);
    if (s.mass) e = addEnergy(e, terms, count);
  });
  return e;
}

template <bool Loaded, bool Energy>
void stage1Chunk(std::size_t count, const double* __restrict Ku, const double* __restrict x, const double* __restrict v,
                 const double* __restrict inverseMass, const double* __restrict f, double q, double gamma, double h,
                 double* __restrict k1, double* __restrict y2, double* __restrict xo, double* __restrict vo,
                 const double* __restrict mass, const double* __restrict foundation, double* __restrict terms) {
  const double half = 0.5 * h, eighth = h * h / 8, sixth = h / 6;
  for (std::size_t i = 0; i < count; ++i) {
    const double A = transformed<Loaded>(inverseMass[i], f, i, 1.0, Ku[i], q, x[i]);
    const double p = v[i] + gamma * x[i];
    k1[i] = A;
    y2[i] = x[i] + half * p + eighth * A;
    xo[i] = x[i] + h * p;
    vo[i] = p + sixth * A;
    if constexpr (Energy) terms[i] = mass[i] * v[i] * v[i] + x[i] * (Ku[i] + foundation[i] * x[i]);
  }
}

double nystromStage1(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* x, const double* v,
                     double* k1, double* y2, double* xo, double* vo, std::size_t begin, std::size_t end, double e) {
  double terms[kChunk];
  forEachChunk(K, x, begin, end, [&](std::size_t start, std::size_t count, const double* Ku) {
    const auto chunk =
        pick<stage1Chunk<true, true>, stage1Chunk<true, false>, stage1Chunk<false, true>, stage1Chunk<false, false>>(s.f, s.mass);
    const std::size_t i = start;
    chunk(count, Ku, x + i, v + i, s.inverseMass + i, s.f ? s.f + i : nullptr, s.q, s.gamma, h, k1 + i, y2 + i, xo + i,
          vo + i, s.mass ? s.mass + i : nullptr, s.foundation ? s.foundation + i : nullptr, terms);
    if (s.mass) e = addEnergy(e, terms, count);
  });
  return e;
}

template <bool Loaded>
void stage2Chunk(std::size_t count, const double* __restrict Ku, const double* __restrict y2,
                 const double* __restrict k1, const double* __restrict inverseMass, const double* __restrict f,
                 double load, double q, double h, double* __restrict y3, double* __restrict xo,
                 double* __restrict vo) {
  const double half2 = h * h / 2, sixth2 = h * h / 6, twoThirds = 2 * h / 3;
  for (std::size_t i = 0; i < count; ++i) {
    const double A = transformed<Loaded>(inverseMass[i], f, i, load, Ku[i], q, y2[i]);
    y3[i] = xo[i] + half2 * A;
    xo[i] = xo[i] + sixth2 * (k1[i] + 2 * A);
    vo[i] = vo[i] + twoThirds * A;
  }
}

void nystromStage2(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* y2, const double* k1,
                   double* y3, double* xo, double* vo, std::size_t begin, std::size_t end) {
  const double load = std::exp(0.5 * s.gamma * h);
  forEachChunk(K, y2, begin, end, [&](std::size_t start, std::size_t count, const double* Ku) {
    const auto chunk = s.f ? stage2Chunk<true> : stage2Chunk<false>;
    const std::size_t i = start;
    chunk(count, Ku, y2 + i, k1 + i, s.inverseMass + i, s.f ? s.f + i : nullptr, load, s.q, h, y3 + i, xo + i, vo + i);
  });
}

template <bool Loaded>
void stage3Chunk(std::size_t count, const double* __restrict Ku, const double* __restrict y3,
                 const double* __restrict inverseMass, const double* __restrict f, double load, double q, double gamma,
                 double h, double shrink, double* __restrict xo, double* __restrict vo) {
  const double sixth = h / 6;
  for (std::size_t i = 0; i < count; ++i) {
    const double A = transformed<Loaded>(inverseMass[i], f, i, load, Ku[i], q, y3[i]);
    const double xi = shrink * xo[i];
    xo[i] = xi;
    vo[i] = shrink * (vo[i] + sixth * A) - gamma * xi;
  }
}

void nystromStage3(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* y3, double* xo,
                   double* vo, std::size_t begin, std::size_t end) {
  const double load = std::exp(s.gamma * h), shrink = std::exp(-s.gamma * h);
  forEachChunk(K, y3, begin, end, [&](std::size_t start, std::size_t count, const double* Ku) {
    const auto chunk = s.f ? stage3Chunk<true> : stage3Chunk<false>;
    const std::size_t i = start;
    chunk(count, Ku, y3 + i, s.inverseMass + i, s.f ? s.f + i : nullptr, load, s.q, s.gamma, h, shrink, xo + i, vo + i);
  });
}

}  // namespace

const NystromKernels& nystromKernels() {
  static constexpr NystromKernels kernels{acceleration,  verletDrift,   verletClose,  modifiedForce,
                                          modifiedClose, nystromStage1, nystromStage2, nystromStage3};
  return kernels;
}

}  // namespace membrane::physics::MEMBRANE_KERNEL_NAMESPACE
