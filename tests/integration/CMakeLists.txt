# Integration tests run the real programs. The main job, small: membrane-peer sphere writes a
# binary PLY that an independent reader (python, no assimp) checks as a viewer would.
add_test(NAME integration.sphere_ply
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_sphere_ply.py $<TARGET_FILE:membrane-peer>
          ${CMAKE_CURRENT_BINARY_DIR}/sphere-l7.ply)
set_tests_properties(integration.sphere_ply PROPERTIES LABELS integration TIMEOUT 120)
