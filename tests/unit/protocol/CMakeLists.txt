membrane_test(protocol_grid_test
  SOURCES tetra_grid_test.cpp tiles_test.cpp
  LIBS membrane::protocol
  LABELS unit)

membrane_test(protocol_vocabulary_test
  SOURCES mgrid_test.cpp poke_test.cpp scene_test.cpp partition_test.cpp endpoint_test.cpp
  LIBS membrane::protocol
  LABELS unit)

membrane_test(protocol_packet_test
  SOURCES packet_test.cpp frame_test.cpp
  LIBS membrane::protocol
  LABELS unit)

# The scene schema agrees with the scenes and with the C++ validator's invalid scenes.
add_test(NAME protocol.scene_schema
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_scenes_schema.py ${PROJECT_SOURCE_DIR})
set_tests_properties(protocol.scene_schema PROPERTIES LABELS unit)
