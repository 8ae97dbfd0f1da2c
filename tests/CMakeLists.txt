# Tests mirror the source tree. Labels (DESIGN.md): unit, integration, browser, container, stability.
find_package(GTest REQUIRED)
include(GoogleTest)

# membrane_test(<name> SOURCES ... LIBS ... LABELS ...): one GoogleTest executable whose tests
# ctest discovers one by one. Assets are passed by path through MEMBRANE_SOURCE_DIR.
function(membrane_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE membrane::options GTest::gtest GTest::gtest_main ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE MEMBRANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}" ENVIRONMENT "OPENBLAS_NUM_THREADS=1"
    DISCOVERY_TIMEOUT 120)
endfunction()

add_subdirectory(unit/protocol)
add_subdirectory(unit/geometry)
add_subdirectory(unit/cli)
add_subdirectory(unit/physics)
add_subdirectory(unit/planner)
add_subdirectory(unit/store)
add_subdirectory(unit/coordinator)
add_subdirectory(integration)
add_subdirectory(browser)
if(MEMBRANE_WITH_RENDER)
  add_subdirectory(unit/render)
endif()
