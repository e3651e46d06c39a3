# Browser end-to-end test of web/ (issue 9): node drives Debian's Chromium through
# playwright-core against a real `skinmap serve`. It skips, saying why, when node,
# Chromium or web/node_modules is missing (a fresh clone without them still passes).
# Screenshots land in BUILD/web-artifacts.
find_program(SKINMAP_NODE node)
if(SKINMAP_NODE)
  add_test(NAME web_e2e COMMAND ${SKINMAP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/e2e.mjs)
  set_tests_properties(web_e2e PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS web
    ENVIRONMENT "SKINMAP_BINARY=$<TARGET_FILE:skinmap>;SKINMAP_WEB_ARTIFACTS=${CMAKE_BINARY_DIR}/web-artifacts")
  # Firefox over WebDriver BiDi; Node 20 has its WebSocket client behind this flag.
  add_test(NAME web_firefox_smoke COMMAND ${SKINMAP_NODE} --experimental-websocket ${CMAKE_CURRENT_SOURCE_DIR}/firefox_smoke.mjs)
  set_tests_properties(web_firefox_smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS web
    ENVIRONMENT "SKINMAP_BINARY=$<TARGET_FILE:skinmap>;SKINMAP_WEB_ARTIFACTS=${CMAKE_BINARY_DIR}/web-artifacts")
  # Both build the client with Vite, which refuses a second build of the same project
  # while one runs: never run them at the same time under ctest -j.
  set_tests_properties(web_e2e web_firefox_smoke PROPERTIES RESOURCE_LOCK skinmap_web_client_build)
else()
  add_test(NAME web_e2e COMMAND ${CMAKE_COMMAND} -E echo "SKIP: node not found; the browser test needs Node.js and web/node_modules")
  set_tests_properties(web_e2e PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP:" LABELS web)
  add_test(NAME web_firefox_smoke COMMAND ${CMAKE_COMMAND} -E echo "SKIP: node not found; the Firefox test needs Node.js")
  set_tests_properties(web_firefox_smoke PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP:" LABELS web)
endif()
