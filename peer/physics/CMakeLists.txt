find_package(Eigen3 3.4 REQUIRED NO_MODULE)

membrane_library(physics
  SOURCES src/membrane_operator.cpp
  PUBLIC_DEPS membrane::geometry Eigen3::Eigen)
