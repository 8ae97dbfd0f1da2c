# The coordinator over real sockets on loopback with a Beast client (GoogleTest), and server/http's
# stop with a connection still busy at its deadline (.ci/test runs it under ASan as well).
membrane_test(coordinator_e2e_test
  SOURCES coordinator_e2e_test.cpp
  LIBS membrane::http membrane::planner
  LABELS integration)
membrane_test(server_stop_test
  SOURCES server_stop_test.cpp
  LIBS membrane::http
  LABELS integration)
# GCC 12 at -O2 under ASan reports Beast's response parser's boost::optional<std::uint64_t>
# (content length) as maybe-uninitialized inside /usr/include (a false positive the
# system-header rule misses after inlining); only the test clients parse responses.
target_compile_options(coordinator_e2e_test PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)

# Integration tests run the real programs. The main job, small: membrane-peer sphere writes a
# binary PLY that an independent reader (python, no assimp) checks as a viewer would.
add_test(NAME integration.sphere_ply
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_sphere_ply.py $<TARGET_FILE:membrane-peer>
          ${CMAKE_CURRENT_BINARY_DIR}/sphere-l7.ply)
set_tests_properties(integration.sphere_ply PROPERTIES LABELS integration TIMEOUT 120)

# membrane-bench's benchmarks run end to end and print every field the issue asks for (no
# timing targets here: those are the bench's to report, on a quiet machine).
if(MEMBRANE_WITH_BENCH)
  add_test(NAME integration.bench_subdivide_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_subdivide.py $<TARGET_FILE:membrane-bench>)
  set_tests_properties(integration.bench_subdivide_fields PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME integration.bench_remesh_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_remesh.py $<TARGET_FILE:membrane-bench>)
  set_tests_properties(integration.bench_remesh_fields PROPERTIES LABELS integration TIMEOUT 300)
  add_test(NAME integration.bench_work_precision_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_work_precision.py $<TARGET_FILE:membrane-bench>
            ${CMAKE_CURRENT_BINARY_DIR}/bench-work-precision)
  set_tests_properties(integration.bench_work_precision_fields PROPERTIES LABELS integration TIMEOUT 300
                       ENVIRONMENT OPENBLAS_NUM_THREADS=1)
endif()

# Re-meshing through the command line: good and bad inputs, the report, memory on 200K faces.
add_test(NAME integration.remesh_cli
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_remesh_cli.py $<TARGET_FILE:membrane-peer>)
set_tests_properties(integration.remesh_cli PROPERTIES LABELS integration TIMEOUT 600)

# The coordinator's API, black-box over loopback: every route and error of server/api/openapi.yaml
# with responses validated against it (python3-jsonschema, -yaml, -websockets), restart
# persistence and heartbeat timeouts; then a user's walk-through with curl only.
if(TARGET membrane-coordinator)
  add_test(NAME integration.coordinator_api
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_coordinator_api.py $<TARGET_FILE:membrane-coordinator>
            ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/coordinator-api $<TARGET_FILE:membrane-peer>)
  set_tests_properties(integration.coordinator_api PROPERTIES LABELS integration TIMEOUT 180)
  add_test(NAME integration.coordinator_curl
    COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/coordinator_curl_test.sh $<TARGET_FILE:membrane-coordinator>
            ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/coordinator-curl $<TARGET_FILE:membrane-peer>)
  set_tests_properties(integration.coordinator_curl PROPERTIES LABELS integration TIMEOUT 180)
endif()

# membrane-bench partition: every field, consistent figures, and our plans within the balance
# and cut targets (deterministic); timing is the bench's to report.
if(MEMBRANE_WITH_BENCH)
  add_test(NAME integration.bench_partition_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_partition.py $<TARGET_FILE:membrane-bench>)
  set_tests_properties(integration.bench_partition_fields PROPERTIES LABELS integration TIMEOUT 300)
endif()

# The coordinator's load benchmark (bench/coordinator_load.sh), short: wrk against it and against
# nginx with the same bytes, and WebSocket observers; fails on a missing field, a failed request or
# a missed event, never on latency (the bench reports those targets; this machine is shared).
# Exit 77 (skipped): wrk, nginx or python3-websockets is not installed.
if(TARGET membrane-coordinator)
  add_test(NAME integration.coordinator_load_quick
    COMMAND bash ${PROJECT_SOURCE_DIR}/bench/coordinator_load.sh --quick --check --coordinator $<TARGET_FILE:membrane-coordinator>)
  set_tests_properties(integration.coordinator_load_quick PROPERTIES LABELS integration TIMEOUT 180 SKIP_RETURN_CODE 77)
  # bench/coordinator_geometry_stall.py at level 8: every field, every transfer byte for byte.
  add_test(NAME integration.coordinator_geometry_stall_quick
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/coordinator_geometry_stall.py --quick --check
            --coordinator $<TARGET_FILE:membrane-coordinator> --peer $<TARGET_FILE:membrane-peer>)
  set_tests_properties(integration.coordinator_geometry_stall_quick PROPERTIES LABELS integration TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# peer/control against a real coordinator in-process on loopback: the REST calls a peer makes and
# their errors, and the control WebSocket (hello, re-plans, routed pokes, heartbeats, reconnecting
# after a restart on the same port and data directory).
membrane_test(coordinator_client_test
  SOURCES coordinator_client_test.cpp
  LIBS membrane::control membrane::http membrane::geometry
  LABELS integration)
# The same false maybe-uninitialized as coordinator_e2e_test's, in Beast's request parser: this
# test runs the coordinator in-process (seen under ASan, RelWithDebInfo).
target_compile_options(coordinator_client_test PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)

# membrane-bench network: every field of the bandwidth lines, raw bit-exact, quantised within half
# a quantum, error falling with bits, no loss on loopback, the target line consistent with them;
# the peers' lines (loose error falling as the rate rises: paced, so alone on the machine, where a
# CI run once saw 240 Hz worse than 30 Hz while another test shared the two cores).
if(MEMBRANE_WITH_BENCH)
  add_test(NAME integration.bench_network_fields
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_network.py $<TARGET_FILE:membrane-bench>
            ${PROJECT_SOURCE_DIR}/scenes/poked-sphere.json)
  set_tests_properties(integration.bench_network_fields PROPERTIES LABELS integration TIMEOUT 120 RUN_SERIAL TRUE)
  if(MEMBRANE_WITH_RENDER)
    # The render bench's fields, frames to observers and poke to pixels through real processes.
    add_test(NAME integration.bench_render_fields
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_render.py $<TARGET_FILE:membrane-bench> ${PROJECT_SOURCE_DIR})
    set_tests_properties(integration.bench_render_fields PROPERTIES LABELS integration TIMEOUT 240)
  endif()
endif()

# A one-peer run opens no network socket (strace sees its socket calls; a control proves it would
# see one). Skipped, saying so, where the machine refuses ptrace.
add_test(NAME integration.one_peer_no_socket
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_one_peer_sockets.py $<TARGET_FILE:membrane-peer>
          ${PROJECT_SOURCE_DIR}/scenes/poked-sphere.json ${CMAKE_CURRENT_BINARY_DIR}/one_peer_sockets)
set_tests_properties(integration.one_peer_no_socket PROPERTIES LABELS integration TIMEOUT 120 SKIP_RETURN_CODE 77)

# Peers over UDP as users run them: a coordinator, two actors and a viewer (real processes on
# 127.0.0.1); the partition, exchange and replication, re-planning, 10% loss, a SIGKILLed actor,
# a coordinator restart (check_peers.py's docstring).
if(TARGET membrane-coordinator)
  add_test(NAME integration.peers
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_peers.py $<TARGET_FILE:membrane-coordinator>
            $<TARGET_FILE:membrane-peer> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/peers)
  set_tests_properties(integration.peers PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE)
  if(MEMBRANE_WITH_RENDER)
    # The peer the scene names renders: an actor of an observed scene without viewers, and the
    # other actor when it leaves (check_scene_renderer.py's docstring).
    add_test(NAME integration.scene_renderer
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_scene_renderer.py $<TARGET_FILE:membrane-coordinator>
              $<TARGET_FILE:membrane-peer> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/scene_renderer)
    set_tests_properties(integration.scene_renderer PROPERTIES LABELS integration TIMEOUT 120)
  endif()
endif()

# fuzz_mesh_file's seed corpus (its findings among them) replayed under valgrind's memcheck
# (tests/fuzz/replay_main.cpp, no sanitizer): the bad reads and writes inside Debian's assimp,
# which is not instrumented, so ASan sees them only when they break its own bookkeeping.
find_program(MEMBRANE_VALGRIND valgrind)
if(MEMBRANE_VALGRIND AND NOT MEMBRANE_SANITIZE AND NOT MEMBRANE_SANITIZE_THREADS)
  add_test(NAME integration.mesh_file_seeds_valgrind
    COMMAND ${MEMBRANE_VALGRIND} -q --error-exitcode=9 --leak-check=no $<TARGET_FILE:replay_mesh_file>
            ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/fuzz_mesh_file)
  set_tests_properties(integration.mesh_file_seeds_valgrind PROPERTIES LABELS integration TIMEOUT 300)
endif()
