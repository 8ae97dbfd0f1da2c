# Browser tests (label browser): webui/ in Debian's Chromium, driven by playwright-core from npm
# (`npm ci --prefix tests/browser`, which .ci/test runs; never a browser download).
find_program(NODE node REQUIRED)
add_test(NAME browser.webui_sessions
  COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/webui_sessions_test.mjs $<TARGET_FILE:membrane-coordinator>
          ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/webui-sessions)
set_tests_properties(browser.webui_sessions PROPERTIES LABELS browser TIMEOUT 120)
