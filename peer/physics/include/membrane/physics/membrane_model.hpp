#pragma once
// The membrane's equation of motion on a grid surface (DESIGN.md, "Physics"):
//   M dv/dt = -B v - (K + F) x + f,   dx/dt = v,
// x the displacement of each distinct node along its rest normal (m), M lumped mass
// (density * area / 3, kg), B = damping * area / 3 (N s/m), K the tension's cotangent
// stiffness (StiffnessStencil), F = foundation * area / 3 (N/m) the optional elastic
// foundation that bounds the zero mode (uniform inflation) of the pure membrane, f the
// forces (N). B and F are proportional to M, so K's modes stay the system's modes.

#include <Eigen/SparseCore>

#include <span>
#include <utility>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/physics/membrane_operator.hpp"
#include "membrane/physics/node_domain.hpp"

namespace membrane::physics {

struct Material {
  double tension = 1.0;     // N/m
  double density = 1.0;     // kg/m^2
  double damping = 0.0;     // N s/m^3 (per area)
  double foundation = 0.0;  // N/m^3 (per area), 0 = a pure membrane
};

class MembraneModel {
 public:
  /// rest: the surface at rest (3 components). invalid_argument for a non-positive tension or
  /// density, or a negative damping or foundation.
  MembraneModel(const geometry::GridField& rest, const Material& material);

  std::size_t size() const { return mass_.size(); }
  const Material& material() const { return material_; }
  const std::vector<double>& mass() const { return mass_; }
  const std::vector<double>& inverseMass() const { return inverseMass_; }
  const StiffnessStencil& stiffness() const { return K_; }

  /// The nodes acceleration() and the explicit integrators compute (every node unless a
  /// partitioned peer says otherwise; NodeDomain). Entries outside it are read, never written.
  const NodeDomain& domain() const { return domain_; }
  /// The nodes outside the domain that its stencils read (its ring of neighbours). In a stage
  /// the integrators hold them at the step's starting values: the ghosts of the last exchange,
  /// frozen over the step.
  const NodeDomain& halo() const { return halo_; }
  /// invalid_argument for a node beyond size().
  void setDomain(NodeDomain domain);

  /// Loose coupling's delay compensation: a peer integrating its domain against ghosts that are
  /// tau seconds old on average feels, through each coupling weight w_ij to a ghost j, the force
  /// w_ij x_j(t - tau) = w_ij x_j(t) - w_ij tau v_j(t) + O(tau^2): across the interface the two
  /// peers' errors inject power 2 w tau (-v_i v_j), positive for the high modes whose neighbours
  /// move against each other, and the membrane blows up within seconds at 30 Hz. Damping
  /// tau * sum_j |w_ij| on each domain node i that reads a ghost (added to B) turns that power
  /// into -w tau (v_i + v_j)^2 <= 0. tau = 0 (the default, and lockstep's) adds nothing.
  /// invalid_argument for a negative or non-finite tau.
  void setInterfaceDelay(double tau);
  double interfaceDelay() const { return interfaceDelay_; }
  /// The domain nodes that got interface damping, with the rate added (1/s).
  const std::vector<std::pair<std::uint32_t, double>>& interfaceDamping() const { return interfaceRate_; }

  /// a = M^-1 (-B v - (K + F) x + f) over the domain; f may be empty (no forces). One sweep
  /// over the stencil. With energy non-null, also *energy: energy(x, v)'s terms summed over the
  /// domain (the whole energy on one peer), from the same sweep.
  void acceleration(std::span<const double> x, std::span<const double> v, std::span<const double> f,
                    std::span<double> a, double* energy = nullptr) const;

  /// Kinetic plus elastic energy of the whole surface, whatever the domain: v'Mv/2 + x'(K+F)x/2.
  double energy(std::span<const double> x, std::span<const double> v) const;
  /// energy()'s terms of the domain's rows, as acceleration() sums them (energy() itself, bit
  /// for bit, when the domain is every node).
  double domainEnergy(std::span<const double> x, std::span<const double> v) const;
  /// The terms of energy() of the given rows only (any nodes, each once): what a change of a
  /// few nodes does to energy() is energyOf(the rows they reach: their own and, for a changed
  /// x, their neighbours') after, less before.
  double energyOf(std::span<const std::uint32_t> rows, std::span<const double> x, std::span<const double> v) const;

  /// Diagonals of B and F (N s/m, N/m per node).
  const std::vector<double>& dampingDiagonal() const { return damping_; }
  const std::vector<double>& foundationDiagonal() const { return foundation_; }
  /// K + F as a sparse matrix (both triangles), built from the stencil: the implicit methods'
  /// and the mode solver's operator, equal to the sweep's.
  const Eigen::SparseMatrix<double>& stiffnessMatrix() const { return KF_; }

  /// Re-assembles K from a deformed surface on the same grid (M, B and F stay: mass is
  /// conserved). runtime_error naming the node for a degenerate triangle; the model is
  /// unchanged then.
  void updateStiffness(const geometry::GridField& deformed);

  /// What bounds an explicit method's step. B and F are proportional to M, so the
  /// first-order system's eigenvalues are -zeta +- sqrt(zeta^2 - w^2) over the eigenvalues w^2
  /// of M^-1 (K + F), zeta = damping / (2 density): real down to -2 zeta for the overdamped
  /// modes, of modulus w at angle acos(zeta / w) from the negative real axis for the others.
  /// w_max^2 comes from a power iteration (its Rayleigh quotient plus 2%), capped by
  /// Gershgorin's bound.
  struct Spectrum {
    double omegaMaxSquared = 0;  // 1/s^2
    double zeta = 0;             // 1/s
  };
  const Spectrum& spectrum() const { return spectrum_; }

 private:
  void rebuildOperators();
  void rebuildInterfaceDamping();

  Material material_;
  StiffnessStencil K_;
  NodeDomain domain_, halo_;
  std::vector<double> mass_, inverseMass_, damping_, foundation_;
  std::vector<double> materialDamping_;                        // B of the material alone
  double interfaceDelay_ = 0;
  std::vector<std::pair<std::uint32_t, double>> interfaceRate_;  // node, M^-1 of its added damping
  Eigen::SparseMatrix<double> KF_;
  Spectrum spectrum_;
  mutable std::vector<double> scratch_;
};

}  // namespace membrane::physics
