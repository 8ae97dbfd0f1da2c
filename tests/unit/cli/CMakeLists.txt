membrane_test(cli_test SOURCES commands_test.cpp LIBS membrane::cli LABELS unit)
