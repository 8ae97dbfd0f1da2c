#include "membrane/physics/membrane_model.hpp"

#include <stdexcept>
#include <string>

namespace membrane::physics {

MembraneModel::MembraneModel(const geometry::GridField& rest, const Material& material)
    : material_(material), K_(rest, material.tension) {
  if (!(material.tension > 0)) throw std::invalid_argument("material.tension must be positive, got " + std::to_string(material.tension));
  if (!(material.density > 0)) throw std::invalid_argument("material.density must be positive, got " + std::to_string(material.density));
  if (!(material.damping >= 0)) throw std::invalid_argument("material.damping must not be negative, got " + std::to_string(material.damping));
  if (!(material.foundation >= 0)) {
    throw std::invalid_argument("material.foundation must not be negative, got " + std::to_string(material.foundation));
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
  scratch_.resize(area.size());
}

void MembraneModel::acceleration(std::span<const double> x, std::span<const double> v, std::span<const double> f,
                                 std::span<double> a) const {
  const std::size_t n = size();
  if (x.size() != n || v.size() != n || a.size() != n || (!f.empty() && f.size() != n)) {
    throw std::invalid_argument("acceleration: vectors must have " + std::to_string(n) + " entries");
  }
  K_.apply(x, scratch_);
  for (std::size_t i = 0; i < n; ++i) {
    const double force = (f.empty() ? 0.0 : f[i]) - damping_[i] * v[i] - scratch_[i] - foundation_[i] * x[i];
    a[i] = inverseMass_[i] * force;
  }
}

double MembraneModel::energy(std::span<const double> x, std::span<const double> v) const {
  K_.apply(x, scratch_);
  double e = 0;
  for (std::size_t i = 0; i < size(); ++i) e += 0.5 * (mass_[i] * v[i] * v[i] + x[i] * scratch_[i] + foundation_[i] * x[i] * x[i]);
  return e;
}

}  // namespace membrane::physics
