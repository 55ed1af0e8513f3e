# HTTP-level tests of the real server binary with node's test runner (Node 20: fetch, http,
# jpeg-js and pngjs from tests/node_modules; `cd tests && npm ci` installs them). The binary
# is started on 127.0.0.1 port 0 by server.mjs; ROVDEPTH_CONFIG, if set, is passed on.
if(TARGET rovdepth)
  # The dive's exact nearest-surface distance at the poses the server reports (see the file).
  add_executable(integration_dive_truth dive_truth_main.cpp)
  target_link_libraries(integration_dive_truth PRIVATE rovdepth_app)
  find_program(NODE_EXECUTABLE node REQUIRED)
  # Every *.test.mjs but live_control, can_joints, gige, recording and calibration: tests of their
  # own below.
  file(GLOB http_test_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.test.mjs)
  list(REMOVE_ITEM http_test_files ${CMAKE_CURRENT_SOURCE_DIR}/live_control.test.mjs
                                   ${CMAKE_CURRENT_SOURCE_DIR}/can_joints.test.mjs
                                   ${CMAKE_CURRENT_SOURCE_DIR}/gige.test.mjs
                                   ${CMAKE_CURRENT_SOURCE_DIR}/recording.test.mjs
                                   ${CMAKE_CURRENT_SOURCE_DIR}/calibration.test.mjs)
  add_test(NAME integration/http
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec ${http_test_files})
  set_tests_properties(integration/http PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>;DIVE_TRUTH_BIN=$<TARGET_FILE:integration_dive_truth>"
    TIMEOUT 300
    # It bounds the glass-to-browser latency (p95 < 1 s): run alone, like the unit "timing"
    # cases, since a full-size dive render beside it on two cores doubles the latency.
    LABELS "integration;timing"
    RUN_SERIAL TRUE)
  # Issue 8 §5, live control: PATCH to status and telemetry, matcher swaps under a viewer, bad
  # inputs, kill -9 persistence, presets, the auth matrix, slow cloud subscribers, the Python
  # sweep example (python3). It prints the PATCH round trip and the RSS figures; run alone too.
  add_test(NAME integration/live_control
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec
            ${CMAKE_CURRENT_SOURCE_DIR}/live_control.test.mjs)
  set_tests_properties(integration/live_control PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>"
    TIMEOUT 300
    LABELS "integration;timing"
    RUN_SERIAL TRUE)
  # Issue 9 §3: CANopen frames on the server's descriptor 3 and a candump log drive the arm pose
  # in the status; a silent node is named. It prints the CAN latency figures; run alone.
  add_test(NAME integration/can_joints
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec
            ${CMAKE_CURRENT_SOURCE_DIR}/can_joints.test.mjs)
  set_tests_properties(integration/can_joints PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>"
    TIMEOUT 300
    LABELS "integration;can;replay;timing"
    RUN_SERIAL TRUE)
  # Issue 9 §4: the dive recorded over REST and replayed to the same distances, frame by frame.
  add_test(NAME integration/recording
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec
            ${CMAKE_CURRENT_SOURCE_DIR}/recording.test.mjs)
  set_tests_properties(integration/recording PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>"
    TIMEOUT 300
    LABELS "integration;replay;timing"
    RUN_SERIAL TRUE)
  # Issue 11 §4: opencv-doc's chessboard pairs calibrated over REST, applied, saved and restarted;
  # skipped (77) without opencv-doc. Its detection and solve share the cores: run alone.
  add_test(NAME integration/calibration
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec
            ${CMAKE_CURRENT_SOURCE_DIR}/calibration.test.mjs)
  set_tests_properties(integration/calibration PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>"
    TIMEOUT 300
    LABELS "integration;calibration"
    SKIP_RETURN_CODE 77
    RUN_SERIAL TRUE)
  # Issue 9 §2: two arv-fake-gv-camera-0.8 feed config/fake-gige.json; one is killed and
  # restarted. In a network namespace of its own (127.0.0.2 on its loopback); skipped where the
  # fake camera or the namespace cannot be had. Prints the kill/restart figures; run alone.
  add_test(NAME integration/gige
    COMMAND ${ROVDEPTH_SOURCE_ROOT}/tests/support/in_gige_namespace.sh
            ${NODE_EXECUTABLE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/gige.test.mjs)
  set_tests_properties(integration/gige PROPERTIES
    ENVIRONMENT "ROVDEPTH_BIN=$<TARGET_FILE:rovdepth>"
    TIMEOUT 180
    LABELS "integration;gige;timing"
    SKIP_RETURN_CODE 77
    RUN_SERIAL TRUE)
endif()
