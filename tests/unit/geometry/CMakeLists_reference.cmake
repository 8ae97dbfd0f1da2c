# Our butterfly against OpenMesh's (bench/reference); included when MEMBRANE_WITH_BENCH is on.
membrane_test(geometry_reference_test
  SOURCES butterfly_reference_test.cpp
  LIBS membrane::geometry membrane::reference
  LABELS unit)
