# bench/cli: membrane-bench's command line.
membrane_test(bench_command_test SOURCES bench_command_test.cpp LIBS membrane::bench_cli LABELS unit)
