membrane_test(physics_operator_test SOURCES membrane_operator_test.cpp integrators_test.cpp LIBS membrane::physics LABELS unit)
membrane_test(physics_solver_test SOURCES sparse_cholesky_test.cpp modes_test.cpp LIBS membrane::physics LABELS unit)
membrane_test(physics_poke_test SOURCES poke_loads_test.cpp LIBS membrane::physics LABELS unit)
membrane_test(physics_simulator_test SOURCES simulator_test.cpp LIBS membrane::physics LABELS unit)
# The stiff and extreme sweep's quick size (bench/physics); the bench runs the whole sweep.
# nlohmann_json comes with membrane::protocol (a public dependency).
if(MEMBRANE_WITH_BENCH)
  membrane_test(physics_stability_test SOURCES stability_sweep_test.cpp LIBS membrane::physics_bench LABELS stability)
endif()
