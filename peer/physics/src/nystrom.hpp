#pragma once
// Internal: the second-order methods' factories, for makeIntegrator (integrators.cpp).
#include <memory>

#include "membrane/physics/integrators.hpp"

namespace membrane::physics::detail {

std::unique_ptr<Integrator> makeStormerVerlet();
std::unique_ptr<Integrator> makeNystrom4();
std::unique_ptr<Integrator> makeVerlet4();

}  // namespace membrane::physics::detail
