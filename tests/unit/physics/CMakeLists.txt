membrane_test(physics_operator_test SOURCES membrane_operator_test.cpp integrators_test.cpp LIBS membrane::physics LABELS unit)
