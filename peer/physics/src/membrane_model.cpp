#include "membrane/physics/membrane_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include "membrane/geometry/cpu.hpp"
#include "sweep_kernels.hpp"

namespace membrane::physics {

MembraneModel::MembraneModel(const geometry::GridField& rest, const Material& material)
    : material_(material), K_(rest, material.tension) {
  if (!(material.tension > 0) || !std::isfinite(material.tension)) {
    throw std::invalid_argument("material.tension must be positive and finite, got " + std::to_string(material.tension));
  }
  if (!(material.density > 0) || !std::isfinite(material.density)) {
    throw std::invalid_argument("material.density must be positive and finite, got " + std::to_string(material.density));
  }
  if (!(material.damping >= 0) || !std::isfinite(material.damping)) {
    throw std::invalid_argument("material.damping must be finite and not negative, got " + std::to_string(material.damping));
  }
  if (!(material.foundation >= 0) || !std::isfinite(material.foundation)) {
    throw std::invalid_argument("material.foundation must be finite and not negative, got " +
                                std::to_string(material.foundation));
  }
  const std::vector<double> area = lumpedMass(rest, 1.0);  // a third of the area around each node
  mass_.resize(area.size());
  inverseMass_.resize(area.size());
  damping_.resize(area.size());
  foundation_.resize(area.size());
  for (std::size_t i = 0; i < area.size(); ++i) {
    mass_[i] = material.density * area[i];
    inverseMass_[i] = 1.0 / mass_[i];
    damping_[i] = material.damping * area[i];
    foundation_[i] = material.foundation * area[i];
  }
  materialDamping_ = damping_;
  scratch_.resize(area.size());
  domain_ = NodeDomain::all(area.size());
  rebuildOperators();
}

void MembraneModel::setDomain(NodeDomain domain) {
  if (!domain.empty() && domain.ranges().back().end > size()) {
    throw std::invalid_argument("setDomain: node " + std::to_string(domain.ranges().back().end - 1) + " is beyond the model's " +
                                std::to_string(size()) + " nodes");
  }
  std::vector<std::uint32_t> halo;
  domain.forEachRange([&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const auto& ring = K_.rings()[i];
      for (int k = 0; k < ring.count; ++k) {
        if (!domain.contains(ring.ids[std::size_t(k)])) halo.push_back(ring.ids[std::size_t(k)]);
      }
    }
  });
  halo_ = NodeDomain::of(halo);
  domain_ = std::move(domain);
  rebuildInterfaceDamping();
}

void MembraneModel::setInterfaceDelay(double tau) {
  if (!(tau >= 0) || !std::isfinite(tau)) throw std::invalid_argument("setInterfaceDelay: tau must be finite and >= 0, got " + std::to_string(tau));
  interfaceDelay_ = tau;
  rebuildInterfaceDamping();
}

void MembraneModel::rebuildInterfaceDamping() {
  damping_ = materialDamping_;
  interfaceRate_.clear();
  if (interfaceDelay_ == 0 || halo_.empty()) return;
  const auto& rings = K_.rings();
  domain_.forEachRange([&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      double coupling = 0;
      for (int k = 0; k < rings[i].count; ++k) {
        if (!domain_.contains(rings[i].ids[std::size_t(k)])) coupling += std::abs(K_.weight(i, std::size_t(k)));
      }
      if (coupling == 0) continue;
      const double added = interfaceDelay_ * coupling;
      damping_[i] += added;
      interfaceRate_.emplace_back(std::uint32_t(i), added * inverseMass_[i]);
    }
  });
}

void MembraneModel::updateStiffness(const geometry::GridField& deformed) {
  if (deformed.components() != 3 || deformed.grid().distinctNodeCount() != size()) {
    throw std::invalid_argument("updateStiffness: the deformed surface is not on the model's grid");
  }
  K_ = StiffnessStencil(deformed, material_.tension);  // throws before anything changes
  rebuildOperators();
  rebuildInterfaceDamping();
}

void MembraneModel::rebuildOperators() {
  const std::size_t n = size();
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(7 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& ring = K_.rings()[i];
    entries.emplace_back(Eigen::Index(i), Eigen::Index(i), K_.diagonal()[i] + foundation_[i]);
    for (int k = 0; k < ring.count; ++k) {
      entries.emplace_back(Eigen::Index(i), Eigen::Index(ring.ids[std::size_t(k)]), K_.weight(i, std::size_t(k)));
    }
  }
  KF_ = Eigen::SparseMatrix<double>(Eigen::Index(n), Eigen::Index(n));
  KF_.setFromTriplets(entries.begin(), entries.end());

  // w_max^2 of M^-1 (K + F): Gershgorin bounds it; a power iteration on the symmetric
  // M^-1/2 (K + F) M^-1/2 estimates it from below, 2% is added for what it has not reached.
  double gershgorin = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double row = std::abs(K_.diagonal()[i]) + foundation_[i];
    for (int k = 0; k < K_.rings()[i].count; ++k) row += std::abs(K_.weight(i, std::size_t(k)));
    gershgorin = std::max(gershgorin, row * inverseMass_[i]);
  }
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> u(n), w(n), z(n);
  for (auto& value : u) value = uniform(random);
  double rayleigh = 0;
  for (int iteration = 0; iteration < 60; ++iteration) {
    double norm = 0;
    for (double value : u) norm += value * value;
    norm = std::sqrt(norm);
    for (std::size_t i = 0; i < n; ++i) z[i] = u[i] / norm * std::sqrt(inverseMass_[i]);
    K_.apply(z, w);
    double next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      w[i] = (w[i] + foundation_[i] * z[i]) * std::sqrt(inverseMass_[i]);
      next += w[i] * u[i] / norm;
    }
    const bool settled = std::abs(next - rayleigh) <= 1e-4 * next;
    rayleigh = next;
    u.swap(w);
    if (settled) break;
  }
  spectrum_.omegaMaxSquared = std::min(gershgorin, 1.02 * rayleigh);
  spectrum_.zeta = material_.damping / (2 * material_.density);
}

void MembraneModel::acceleration(std::span<const double> x, std::span<const double> v, std::span<const double> f,
                                 std::span<double> a, double* energy) const {
  const std::size_t n = size();
  if (x.size() != n || v.size() != n || a.size() != n || (!f.empty() && f.size() != n)) {
    throw std::invalid_argument("acceleration: vectors must have " + std::to_string(n) + " entries");
  }
  // One sweep: (K x)_i at each node, then the acceleration. B and F are proportional to M, so
  // M^-1 B and M^-1 F are the constants damping / density and foundation / density.
  const double* xp = x.data();
  const double cb = material_.damping / material_.density, cf = material_.foundation / material_.density;
  // One fused pass a range, the hot loop (sweep_kernels.hpp): the same bits with wider vectors
  // where the CPU has them.
  const AccelerationTerms terms{xp, v.data(), f.empty() ? nullptr : f.data(), inverseMass_.data(), cb, cf, a.data(),
                                energy ? mass_.data() : nullptr, energy ? foundation_.data() : nullptr};
  const bool hasAvx2 = geometry::cpuHasAvx2();
  double e = 0;
  domain_.forEachRange([&](std::size_t begin, std::size_t end) {
    e = hasAvx2 ? avx2::accelerate(K_, terms, begin, end, e) : baseline::accelerate(K_, terms, begin, end, e);
  });
  if (energy) *energy = 0.5 * e;
  // Loose coupling's interface damping (setInterfaceDelay), beyond the material's.
  for (const auto& [i, rate] : interfaceRate_) a[i] -= rate * v[i];
}

double MembraneModel::energy(std::span<const double> x, std::span<const double> v) const {
  if (x.size() != size() || v.size() != size()) throw std::invalid_argument("energy: vectors must have " + std::to_string(size()) + " entries");
  double e = 0;
  K_.sweep(x.data(), [&](std::size_t i, double Kx) { e += mass_[i] * v[i] * v[i] + x[i] * (Kx + foundation_[i] * x[i]); });
  return 0.5 * e;
}

double MembraneModel::domainEnergy(std::span<const double> x, std::span<const double> v) const {
  if (x.size() != size() || v.size() != size()) throw std::invalid_argument("domainEnergy: vectors must have " + std::to_string(size()) + " entries");
  double e = 0;
  domain_.forEachRange([&](std::size_t begin, std::size_t end) {
    K_.sweep(x.data(), begin, end, [&](std::size_t i, double Kx) { e += mass_[i] * v[i] * v[i] + x[i] * (Kx + foundation_[i] * x[i]); });
  });
  return 0.5 * e;
}

double MembraneModel::energyOf(std::span<const std::uint32_t> rows, std::span<const double> x, std::span<const double> v) const {
  if (x.size() != size() || v.size() != size()) throw std::invalid_argument("energyOf: vectors must have " + std::to_string(size()) + " entries");
  double e = 0;
  for (const std::uint32_t row : rows) {
    K_.sweep(x.data(), row, std::size_t(row) + 1,
             [&](std::size_t i, double Kx) { e += mass_[i] * v[i] * v[i] + x[i] * (Kx + foundation_[i] * x[i]); });
  }
  return 0.5 * e;
}

}  // namespace membrane::physics
