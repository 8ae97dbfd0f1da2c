find_package(Eigen3 3.4 REQUIRED NO_MODULE)

membrane_library(physics
  SOURCES src/membrane_operator.cpp src/membrane_model.cpp src/integrators.cpp
  PUBLIC_DEPS membrane::geometry Eigen3::Eigen)
