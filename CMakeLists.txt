cmake_minimum_required(VERSION 3.25)
project(rovdepth VERSION 0.1.0 LANGUAGES CXX)

# Everything a module needs is found once, here; modules only name targets.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ROVDEPTH_WERROR "Treat warnings as errors (on in CI)" OFF)
option(ROVDEPTH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ROVDEPTH_BUILD_TESTS "Build the tests" ON)
option(ROVDEPTH_FUZZ "Build the libFuzzer targets of tests/fuzz (Clang only; tests/fuzz/run)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
# GCC 12 at -O3 reports -Wrestrict inside libstdc++'s std::string code (GCC bug 105329), a false
# positive that would otherwise fail -Werror builds on ordinary string concatenation.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
if(ROVDEPTH_WERROR)
  add_compile_options(-Werror)
endif()
if(ROVDEPTH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ROVDEPTH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ROVDEPTH_FUZZ needs Clang (libFuzzer): configure with CXX=clang++")
  endif()
  # Every library gets libFuzzer's coverage hooks and the sanitizers; only the fuzz targets link
  # libFuzzer itself (-fsanitize=fuzzer, in tests/fuzz), so the libraries keep no main of theirs.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# Asserts are programmer-error checks and stay on in every build type.
string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")
string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_RELEASE "${CMAKE_CXX_FLAGS_RELEASE}")
string(REPLACE "-O2" "-O3" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(libwebsockets REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(ZLIB REQUIRED)  # the point-cloud message (deflate; shared/cloud.md)
# GigE Vision cameras (server/sources/gige_stereo.*): Aravis, Debian's libaravis-dev.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
# Calibration (server/calibration): the Rahman–Krouglicof solve, Debian's libceres-dev.
find_package(Ceres 2.1 REQUIRED)

set(ROVDEPTH_SOURCE_ROOT ${CMAKE_CURRENT_SOURCE_DIR})
# Which server/ modules and tests/ suites to configure (all by default). A narrower list lets
# one module be built and tested alone while others are being changed.
set(ROVDEPTH_ONLY "" CACHE STRING "Semicolon list of modules/suites to build (empty = all)")

# rovdepth_module(NAME SOURCES ... DEPS ...): one static library per server/ folder,
# target rovdepth_NAME, includes as "NAME/header.h" from server/.
function(rovdepth_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS" ${ARGN})
  add_library(rovdepth_${name} STATIC ${M_SOURCES})
  target_include_directories(rovdepth_${name} PUBLIC ${ROVDEPTH_SOURCE_ROOT}/server)
  target_link_libraries(rovdepth_${name} PUBLIC ${M_DEPS})
  target_compile_definitions(rovdepth_${name} PUBLIC
    ROVDEPTH_SOURCE_DIR="${ROVDEPTH_SOURCE_ROOT}" ROVDEPTH_VERSION="${PROJECT_VERSION}")
endfunction()

add_subdirectory(server)

if(ROVDEPTH_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # rovdepth_test(MODULE NAME [TIMING] [LABELS ...] SOURCES ... DEPS ...): a GoogleTest binary
  # whose cases appear in CTest one by one as MODULE/Suite.Case, labelled "unit" and LABELS
  # (e.g. "can", to run one input's tests with ctest -L can). TIMING: its cases assert
  # wall-clock or CPU-time bounds, so they are labelled "unit;timing" and run alone (RUN_SERIAL:
  # under `ctest -j` another test sharing the cores would make them flake). The labels are set
  # by a script CTest includes after the discovered tests (gtest_discover_tests of CMake 3.25
  # splits a list given in PROPERTIES).
  # The test binaries' own code (GoogleTest cases, fixtures, checks) is compiled at -O1 without
  # debug information: it spends its time in the libraries under test, which keep the build
  # type's flags, and the test sources are half of all there is to compile (measured on a test
  # source: 36 s at -O3 -g, 18 s at -O1). Set it empty to debug a test.
  if(ROVDEPTH_SANITIZE OR ROVDEPTH_FUZZ OR NOT CMAKE_BUILD_TYPE MATCHES "Rel")
    set(test_compile_default "")
  else()
    set(test_compile_default "-O1;-g0")
  endif()
  set(ROVDEPTH_TEST_COMPILE_OPTIONS "${test_compile_default}" CACHE STRING
      "Compile options of the test binaries' own sources (after the build type's)")
  function(rovdepth_test module name)
    cmake_parse_arguments(T "TIMING" "" "SOURCES;DEPS;LABELS" ${ARGN})
    set(target ${module}_${name})
    add_executable(${target} ${T_SOURCES})
    target_compile_options(${target} PRIVATE ${ROVDEPTH_TEST_COMPILE_OPTIONS})
    target_link_libraries(${target} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main)
    target_include_directories(${target} PRIVATE ${ROVDEPTH_SOURCE_ROOT}/tests)
    gtest_discover_tests(${target} TEST_PREFIX "${module}/" DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "ROVDEPTH_SOURCE_DIR=${ROVDEPTH_SOURCE_ROOT}" LABELS unit)
    if(T_TIMING OR T_LABELS)
      set(labels unit ${T_LABELS})
      set(serial "")
      if(T_TIMING)
        list(APPEND labels timing)
        set(serial " RUN_SERIAL TRUE")
      endif()
      list(JOIN labels ";" labels)
      set(script ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
      file(WRITE ${script}
        "set_tests_properties(\${${target}_TESTS} PROPERTIES LABELS \"${labels}\"${serial})\n")
      set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${script})
    endif()
  endfunction()
  add_subdirectory(tests)
endif()
