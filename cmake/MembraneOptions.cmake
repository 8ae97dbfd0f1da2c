# Options, warnings and the helper that declares one library target per concern.
# Flags live on targets (membrane_options below), never in CMAKE_CXX_FLAGS.

option(MEMBRANE_BUILD_TESTS "Build the tests" ON)
option(MEMBRANE_WITH_BENCH "Build membrane-bench and the peer libraries it compares with (OpenMesh, Boost.Odeint, METIS)" ON)
option(MEMBRANE_WITH_RENDER "Build off-screen rendering (OSMesa): the raster lookup, later frames for observers" ON)
option(MEMBRANE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (CI presets)" OFF)
option(MEMBRANE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MEMBRANE_SANITIZE_THREADS "Build with ThreadSanitizer (not with MEMBRANE_SANITIZE)" OFF)
option(MEMBRANE_FUZZ "Build the libFuzzer targets of tests/fuzz (Clang), everything under ASan and UBSan" OFF)
option(MEMBRANE_FUZZ_SANITIZE "With MEMBRANE_FUZZ: ASan and UBSan too (OFF: coverage alone, glibc's heap checks, and speed)" ON)
if(MEMBRANE_SANITIZE AND MEMBRANE_SANITIZE_THREADS)
  message(FATAL_ERROR "MEMBRANE_SANITIZE and MEMBRANE_SANITIZE_THREADS exclude each other: pick one")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

add_library(membrane_options INTERFACE)
add_library(membrane::options ALIAS membrane_options)
target_compile_features(membrane_options INTERFACE cxx_std_20)
target_compile_options(membrane_options INTERFACE
  -Wall -Wextra -Wpedantic
  # Bit-for-bit reproducible numerics: never contract a*b+c into an FMA behind our back.
  -ffp-contract=off
  # GCC 12 reports false -Wrestrict overlaps inside std::string's operator+ at -O2 and above
  # (GCC bug 105329, fixed in 13); it would fail -Werror builds on correct code.
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>
  $<$<BOOL:${MEMBRANE_WARNINGS_AS_ERRORS}>:-Werror>)
if(MEMBRANE_SANITIZE)
  target_compile_options(membrane_options INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(membrane_options INTERFACE -fsanitize=address,undefined)
endif()
if(MEMBRANE_SANITIZE_THREADS)
  # -Wno-tsan: Boost.Asio's atomic_thread_fence, which TSan does not model, warns 124 times a
  # build; it synchronises nothing our tests rely on that a mutex or atomic does not also order.
  target_compile_options(membrane_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer -Wno-tsan)
  target_link_options(membrane_options INTERFACE -fsanitize=thread)
endif()
if(MEMBRANE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MEMBRANE_FUZZ needs Clang (libFuzzer): configure with the fuzz preset")
  endif()
  # Coverage for libFuzzer in every library; the fuzz targets link its main (tests/fuzz).
  if(MEMBRANE_FUZZ_SANITIZE)
    target_compile_options(membrane_options INTERFACE
      -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(membrane_options INTERFACE -fsanitize=address,undefined)
  else()
    target_compile_options(membrane_options INTERFACE -fsanitize=fuzzer-no-link -fno-omit-frame-pointer)
  endif()
endif()
if(MEMBRANE_SANITIZE OR MEMBRANE_SANITIZE_THREADS OR MEMBRANE_FUZZ)
  # Line tables only (after RelWithDebInfo's -g, so this one stands): a sanitizer's report still
  # names file and line, and the CI build that carries it compiles a fifth faster (54 s to 42 s
  # for network_session_test.cpp under ASan).
  target_compile_options(membrane_options INTERFACE -g1)
endif()
set(CMAKE_CXX_EXTENSIONS OFF)

# membrane_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Declares membrane_<name> with alias membrane::<name>, public headers in ./include.
function(membrane_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(membrane_${name} ${ARG_SOURCES})
  add_library(membrane::${name} ALIAS membrane_${name})
  target_include_directories(membrane_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(membrane_${name} PUBLIC membrane::options ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()
