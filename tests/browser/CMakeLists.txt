# Browser tests: the page's logic under node, and the dashboard itself in headless Chromium
# against the real server. Chromium missing → a page test is reported as skipped (exit 77).
# Timeouts are several times a quiet run's: a loaded machine slows Chromium far more than the
# server.
find_program(ROVDEPTH_NODE node)
if(NOT ROVDEPTH_NODE)
  message(STATUS "browser tests: node not found, not registered")
  return()
endif()

# Pure logic under node: no server, no browser.
function(rovdepth_browser_logic_test name)
  add_test(NAME browser/${name}
    COMMAND ${ROVDEPTH_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(browser/${name} PROPERTIES TIMEOUT 60)
endfunction()

rovdepth_browser_logic_test(pilot_logic)
rovdepth_browser_logic_test(dashboard_logic)
rovdepth_browser_logic_test(video_logic)
rovdepth_browser_logic_test(cloud_logic)
rovdepth_browser_logic_test(widgets_logic)

# web/vendor/ (committed, served as ES modules) is exactly what web/package-lock.json installs.
add_test(NAME browser/vendor
  COMMAND ${ROVDEPTH_NODE} ${PROJECT_SOURCE_DIR}/web/vendor.mjs --check)
set_tests_properties(browser/vendor PROPERTIES TIMEOUT 30)

if(TARGET rovdepth)
  # The page in headless Chromium against the server built here.
  function(rovdepth_browser_page_test name timeout_s)
    add_test(NAME browser/${name}
      COMMAND ${ROVDEPTH_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/with_chromium.mjs
              --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
    set_tests_properties(browser/${name} PROPERTIES
      ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>;ARTIFACT_DIR=${CMAKE_BINARY_DIR}/artifacts/browser"
      TIMEOUT ${timeout_s}
      SKIP_RETURN_CODE 77
      LABELS "browser;timing"
      # Alone: each runs the whole pipeline (ELAS at the dive's rate) plus a software-rendering
      # Chromium, which fills two cores. With unit tests beside it (CI, ctest -j2) the page's
      # 1 s status limit was missed and it said CONNECTION LOST, rightly but failing the test.
      RUN_SERIAL TRUE)
  endfunction()

  rovdepth_browser_page_test(pilot_page 600)
  # The page against a server whose reads need a role: sign-in, sign-out, a live colour map.
  rovdepth_browser_page_test(pilot_access 300)
  # The dashboard's frame: layouts, keys, kept and server-saved arrangements, the side view.
  rovdepth_browser_page_test(dashboard_layouts 900)
  # axe-core and text contrast in every layout.
  rovdepth_browser_page_test(dashboard_a11y 400)
  rovdepth_browser_page_test(dashboard_video 900)
  rovdepth_browser_page_test(dashboard_cloud 1200)
  rovdepth_browser_page_test(dashboard_params 360)
  # Issue 11 §4: the Calibrate window on opencv-doc's chessboard pairs (skipped without them).
  rovdepth_browser_page_test(dashboard_calibrate 360)
endif()
