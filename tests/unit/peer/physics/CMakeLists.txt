# peer/physics: the operator, the integrators, CHOLMOD and the modes, pokes, the simulator.
membrane_test(physics_operator_test SOURCES membrane_operator_test.cpp integrators_test.cpp nystrom_test.cpp stage_kernels_test.cpp
              LIBS membrane::physics LABELS unit)
# These compare both builds of the sweep's, the second-order methods' and the embedded pairs' stage
# kernels (private to peer/physics).
target_include_directories(physics_operator_test PRIVATE ${PROJECT_SOURCE_DIR}/peer/physics/src)
membrane_test(physics_solver_test SOURCES sparse_cholesky_test.cpp modes_test.cpp LIBS membrane::physics LABELS unit)
membrane_test(physics_poke_test SOURCES poke_loads_test.cpp LIBS membrane::physics LABELS unit)
membrane_test(physics_simulator_test SOURCES simulator_test.cpp interface_damping_test.cpp LIBS membrane::physics LABELS unit)
# The stiffness switch's step prediction (switch_prediction.hpp, private too).
target_include_directories(physics_simulator_test PRIVATE ${PROJECT_SOURCE_DIR}/peer/physics/src)
