# Labels (DESIGN.md): unit, integration, browser, container, stability; fuzz (tests/fuzz, the
# fuzz preset only).
find_package(GTest REQUIRED)
include(GoogleTest)

# unit_tests builds every executable of the label unit and nothing else: the sanitizer builds
# of .ci/test run only those, so they need not compile the benches, CLIs and integration tests.
add_custom_target(unit_tests)

# membrane_test(<name> SOURCES ... LIBS ... LABELS ...): one GoogleTest executable whose tests
# ctest discovers one by one. Assets are passed by path through MEMBRANE_SOURCE_DIR.
function(membrane_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  if("unit" IN_LIST ARG_LABELS)
    add_dependencies(unit_tests ${name})
  endif()
  target_link_libraries(${name} PRIVATE membrane::options GTest::gtest GTest::gtest_main ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)  # helpers tests share
  target_compile_definitions(${name} PRIVATE MEMBRANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}" ENVIRONMENT "OPENBLAS_NUM_THREADS=1"
    DISCOVERY_TIMEOUT 120)
endfunction()

# tests/unit/<part>/<folder> follows the source tree; tests/integration runs real processes and
# sockets on loopback; tests/browser drives webui/ in Chromium; tests/container runs docker/test.sh.
add_subdirectory(unit/protocol)
add_subdirectory(unit/peer/geometry)
add_subdirectory(unit/peer/remesh)
add_subdirectory(unit/peer/physics)
add_subdirectory(unit/peer/net)
if(MEMBRANE_WITH_RENDER)
  add_subdirectory(unit/peer/render)
endif()
add_subdirectory(unit/peer/session)
add_subdirectory(unit/peer/cli)
add_subdirectory(unit/server/planner)
add_subdirectory(unit/server/store)
add_subdirectory(unit/server/api)
if(MEMBRANE_WITH_BENCH)
  add_subdirectory(unit/bench)
endif()
# fuzz_mesh_file's inputs replayed without libFuzzer or sanitizers (tests/fuzz/replay_main.cpp),
# for valgrind: integration.mesh_file_seeds_valgrind, and a campaign's corpus by hand.
add_executable(replay_mesh_file fuzz/fuzz_mesh_file.cpp fuzz/replay_main.cpp)
target_link_libraries(replay_mesh_file PRIVATE membrane::options membrane::remesh)

add_subdirectory(integration)
add_subdirectory(browser)
add_subdirectory(container)
