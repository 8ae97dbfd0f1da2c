# bench/partition: the partition bench against METIS on a quick setting.
membrane_test(partition_bench_test
  SOURCES partition_bench_test.cpp
  LIBS membrane::partition_bench  # nlohmann-json comes with membrane::protocol
  LABELS unit)
