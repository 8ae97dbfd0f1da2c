# Integration tests run the real programs. The main job, small: membrane-peer sphere writes a
# binary PLY that an independent reader (python, no assimp) checks as a viewer would.
add_test(NAME integration.sphere_ply
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_sphere_ply.py $<TARGET_FILE:membrane-peer>
          ${CMAKE_CURRENT_BINARY_DIR}/sphere-l7.ply)
set_tests_properties(integration.sphere_ply PROPERTIES LABELS integration TIMEOUT 120)

# The benchmark runs end to end and prints every field the issue asks for (no timing targets
# here: those are the bench's to report, on a quiet machine).
if(MEMBRANE_WITH_BENCH)
  add_test(NAME integration.bench_subdivide_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_subdivide.py $<TARGET_FILE:membrane-peer>)
  set_tests_properties(integration.bench_subdivide_fields PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME integration.bench_remesh_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_remesh.py $<TARGET_FILE:membrane-peer>)
  set_tests_properties(integration.bench_remesh_fields PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME integration.bench_work_precision_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_work_precision.py $<TARGET_FILE:membrane-peer>
            ${CMAKE_CURRENT_BINARY_DIR}/bench-work-precision)
  set_tests_properties(integration.bench_work_precision_fields PROPERTIES LABELS integration TIMEOUT 300
                       ENVIRONMENT OPENBLAS_NUM_THREADS=1)
endif()

# Re-meshing through the command line: good and bad inputs, the report, memory on 200K faces.
add_test(NAME integration.remesh_cli
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_remesh_cli.py $<TARGET_FILE:membrane-peer>)
set_tests_properties(integration.remesh_cli PROPERTIES LABELS integration TIMEOUT 600)
