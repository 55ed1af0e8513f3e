# Browser tests: the pilot page's logic under node, and the page itself in headless Chromium
# against the real server. Chromium missing → the page test is reported as skipped (exit 77).
find_program(ROVDEPTH_NODE node)
if(NOT ROVDEPTH_NODE)
  message(STATUS "browser tests: node not found, not registered")
  return()
endif()

add_test(NAME browser/pilot_logic
  COMMAND ${ROVDEPTH_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/pilot_logic.test.mjs)
set_tests_properties(browser/pilot_logic PROPERTIES TIMEOUT 60)

# web/vendor/ (committed, served as ES modules) is exactly what web/package-lock.json installs.
add_test(NAME browser/vendor
  COMMAND ${ROVDEPTH_NODE} ${PROJECT_SOURCE_DIR}/web/vendor.mjs --check)
set_tests_properties(browser/vendor PROPERTIES TIMEOUT 30)

if(TARGET rovdepth)
  add_test(NAME browser/pilot_page
    COMMAND ${ROVDEPTH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/with_chromium.mjs
            --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/pilot_page.test.mjs)
  set_tests_properties(browser/pilot_page PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>;ARTIFACT_DIR=${CMAKE_BINARY_DIR}/artifacts/browser"
    TIMEOUT 120
    SKIP_RETURN_CODE 77
    # One Chromium at a time: two would fight over the machine's two cores.
    RESOURCE_LOCK chromium)
  # The page against a server whose reads need a role: sign-in, sign-out, a live colour map.
  add_test(NAME browser/pilot_access
    COMMAND ${ROVDEPTH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/with_chromium.mjs
            --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/pilot_access.test.mjs)
  set_tests_properties(browser/pilot_access PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>;ARTIFACT_DIR=${CMAKE_BINARY_DIR}/artifacts/browser"
    TIMEOUT 120
    SKIP_RETURN_CODE 77
    RESOURCE_LOCK chromium)
endif()
