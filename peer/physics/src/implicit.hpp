#pragma once
// Internal: the implicit integrators' factories, for makeIntegrator (integrators.cpp).
#include <memory>

#include "membrane/physics/integrators.hpp"

namespace membrane::physics::detail {

std::unique_ptr<Integrator> makeImplicitEuler();
std::unique_ptr<Integrator> makeImplicitTrapezoid();
std::unique_ptr<Integrator> makeImplicitBdf2(const Tolerances& tolerances);

}  // namespace membrane::physics::detail
