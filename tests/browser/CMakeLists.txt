# Browser tests (label browser): webui/ in Debian's Chromium, driven by playwright-core from npm
# (`npm ci --prefix tests/browser`, which .ci/test runs; never a browser download). Without
# node (a plain Debian 12 has none; .ci/deps installs it) they are left out, said so here.
find_program(MEMBRANE_NODE node)
if(NOT MEMBRANE_NODE)
  message(STATUS "browser tests: skipped (no node on PATH; bash .ci/deps installs Debian's nodejs and npm)")
  return()
endif()
add_test(NAME browser.webui_sessions
  COMMAND ${MEMBRANE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/webui_sessions_test.mjs $<TARGET_FILE:membrane-coordinator>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/webui-sessions)
set_tests_properties(browser.webui_sessions PROPERTIES LABELS browser TIMEOUT 120)
# The observer view's pure logic (webui/observer.js) under node's own test runner: no browser,
# but it lives with the web UI's tests.
add_test(NAME browser.webui_logic COMMAND ${MEMBRANE_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/observer_logic_test.mjs)
set_tests_properties(browser.webui_logic PROPERTIES LABELS browser TIMEOUT 60)
# Frames need a viewer that renders: only where the peer is built with OSMesa.
if(MEMBRANE_WITH_RENDER)
  add_test(NAME browser.webui_observer
    COMMAND ${MEMBRANE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/webui_observer_test.mjs $<TARGET_FILE:membrane-coordinator>
            $<TARGET_FILE:membrane-peer> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/webui-observer)
  set_tests_properties(browser.webui_observer PROPERTIES LABELS browser TIMEOUT 180)
else()
  message(STATUS "browser.webui_observer: skipped (MEMBRANE_WITH_RENDER is OFF: no peer renders frames)")
endif()
