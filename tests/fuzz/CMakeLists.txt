# libFuzzer targets (issue 14): every parser and handler that takes bytes from outside, each
# with a seed corpus in corpus/<target>. Built by the fuzz preset only (Clang; ASan and UBSan
# on everything, see MEMBRANE_FUZZ). `ctest --preset fuzz` runs each for a few seconds (label
# fuzz, in .ci/test); bench/fuzz.sh SECONDS runs them longer and reports executions as JSON.
add_custom_target(fuzz_targets)

# membrane_fuzz(<name> LIBS ...): tests/fuzz/<name>.cpp, and its short run under ctest. New
# inputs go to a corpus of the build tree (the seeds stay as committed), crashes beside it.
function(membrane_fuzz name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE membrane::options ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)  # helpers the tests share
  target_compile_definitions(${name} PRIVATE MEMBRANE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_targets ${name})
  add_test(NAME fuzz.${name}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh $<TARGET_FILE:${name}> ${MEMBRANE_FUZZ_TEST_SECONDS}
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_BINARY_DIR}/work/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300 ENVIRONMENT FUZZ_SEED=1)
endfunction()

set(MEMBRANE_FUZZ_TEST_SECONDS 10 CACHE STRING "How long ctest runs each fuzz target")

membrane_fuzz(fuzz_mgrid LIBS membrane::protocol)
membrane_fuzz(fuzz_frame LIBS membrane::protocol)
membrane_fuzz(fuzz_packet LIBS membrane::protocol)
membrane_fuzz(fuzz_scene LIBS membrane::protocol)
membrane_fuzz(fuzz_coordinator LIBS membrane::api)
membrane_fuzz(fuzz_mesh LIBS membrane::remesh)
membrane_fuzz(fuzz_mesh_file LIBS membrane::remesh)
