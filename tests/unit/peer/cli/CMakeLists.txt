membrane_test(cli_test SOURCES commands_test.cpp simulate_test.cpp LIBS membrane::cli LABELS unit)
