find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/**/test_*.cpp is one GoogleTest suite linked into robus_tests.
file(GLOB_RECURSE ROBUS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# The PCL-written PCD fixtures (tests/test_io_pcd_pcl.cpp) are written and read back with PCL itself:
# a program of their own, so that PCL's heavy headers and flags stay out of the other suites.
list(FILTER ROBUS_TEST_SOURCES EXCLUDE REGEX "/test_io_pcd_pcl\\.cpp$")
list(FILTER ROBUS_TEST_SOURCES EXCLUDE REGEX "/test_fuzz_regressions\\.cpp$")
# ROBUS_TEST_SUITES: a regular expression over the suites' file names (e.g. "^test_(core|record)_"):
# robus_tests is then made of the matching suites only and links only the layers they include,
# so that a slow build (a sanitizer's on a loaded machine, docs/testing.md) can build and run a
# part of the suite without compiling every layer. Empty: every suite, every layer.
set(ROBUS_TEST_SUITES "" CACHE STRING "Regex over tests/test_*.cpp file names to build (empty: all)")
set(ROBUS_TEST_LAYERS robus)
if(ROBUS_TEST_SUITES)
  set(selected "")
  foreach(src ${ROBUS_TEST_SOURCES})
    get_filename_component(file ${src} NAME)
    if(file MATCHES "${ROBUS_TEST_SUITES}")
      list(APPEND selected ${src})
    endif()
  endforeach()
  if(NOT selected)
    message(FATAL_ERROR "ROBUS_TEST_SUITES '${ROBUS_TEST_SUITES}' matches no tests/test_*.cpp")
  endif()
  # The test binary's operator new (the allocation counter some suites use) is always in.
  set(ROBUS_TEST_SOURCES ${selected} ${CMAKE_CURRENT_SOURCE_DIR}/test_allocation_counter.cpp)
  list(REMOVE_DUPLICATES ROBUS_TEST_SOURCES)
  robus_included_layers(ROBUS_TEST_LAYERS ${ROBUS_TEST_SOURCES})
  # Some suites make their fixtures with OpenCV itself (test_record_loopback.cpp), which no layer
  # they include shows in its headers.
  list(APPEND ROBUS_TEST_LAYERS robus_opencv)
  message(STATUS "robus_tests: ${ROBUS_TEST_SUITES}: ${ROBUS_TEST_LAYERS}")
endif()
add_executable(robus_tests ${ROBUS_TEST_SOURCES})
target_link_libraries(robus_tests PRIVATE ${ROBUS_TEST_LAYERS} GTest::gtest GTest::gtest_main)
# CGAL (header-only) is the exact-geodesic reference of the geodesic tests; it needs GMP/MPFR.
find_library(GMP_LIBRARY gmp REQUIRED)
find_library(MPFR_LIBRARY mpfr REQUIRED)
target_link_libraries(robus_tests PRIVATE ${MPFR_LIBRARY} ${GMP_LIBRARY})
# KDL is the second rigid-body implementation the robot-model tests compare against.
find_package(orocos_kdl REQUIRED)
# kdl_parser's own CMake config drags in ROS's ament: find the library directly.
find_library(KDL_PARSER_LIBRARY kdl_parser REQUIRED)
find_library(URDFDOM_MODEL_LIBRARY urdfdom_model REQUIRED)
target_include_directories(robus_tests SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS} )
target_link_libraries(robus_tests PRIVATE ${orocos_kdl_LIBRARIES} ${KDL_PARSER_LIBRARY} ${URDFDOM_MODEL_LIBRARY})
target_compile_definitions(robus_tests PRIVATE
  ROBUS_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  ROBUS_EXAMPLES_DIR="${CMAKE_SOURCE_DIR}/examples"
  ROBUS_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
# The OpenIGTLink tests read the live server with libopenigtlink itself (tests/igtl_test_client.h).
target_link_libraries(robus_tests PRIVATE ${OPENIGTLINK_LIBRARY})
# Two suites run tools of bin/: building robus_tests alone (scripts/sanitize.sh --unit) builds them too.
foreach(pair "test_vision_hand_eye_session.cpp hand-eye" "test_vision_stereo_sequence.cpp stereo-cloud")
  separate_arguments(pair)
  list(GET pair 0 suite)
  list(GET pair 1 tool)
  if("${CMAKE_CURRENT_SOURCE_DIR}/${suite}" IN_LIST ROBUS_TEST_SOURCES)
    add_dependencies(robus_tests ${tool})
  endif()
endforeach()
gtest_discover_tests(robus_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# The inputs the fuzzers found, replayed in the ordinary build through the fuzz harnesses
# themselves (fuzz/harness_*.cpp, docs/fuzzing.md): a program of its own, with fuzz/ on its
# include path.
if(NOT ROBUS_TEST_SUITES OR "test_fuzz_regressions.cpp" MATCHES "${ROBUS_TEST_SUITES}")
  file(GLOB ROBUS_FUZZ_HARNESSES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/fuzz/harness_*.cpp)
  add_executable(robus_fuzz_regression_tests ${CMAKE_CURRENT_SOURCE_DIR}/test_fuzz_regressions.cpp ${ROBUS_FUZZ_HARNESSES})
  target_include_directories(robus_fuzz_regression_tests PRIVATE ${CMAKE_SOURCE_DIR}/fuzz)
  target_link_libraries(robus_fuzz_regression_tests PRIVATE robus ${OPENIGTLINK_LIBRARY} GTest::gtest GTest::gtest_main)
  target_compile_definitions(robus_fuzz_regression_tests PRIVATE ROBUS_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  # Under ASan (scripts/sanitize.sh) the slow unwinder at every malloc: libhdf5 has no frame
  # pointers, and its own leak on a corrupt object header (a session_h5 input) is suppressed by
  # function name (scripts/sanitizers/lsan.supp), which only a full stack shows.
  gtest_discover_tests(robus_fuzz_regression_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
    ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::fast_unwind_on_malloc=0")
endif()
if(NOT ROBUS_TEST_SUITES OR "test_io_pcd_pcl.cpp" MATCHES "${ROBUS_TEST_SUITES}")
  add_executable(robus_pcd_pcl_tests ${CMAKE_CURRENT_SOURCE_DIR}/test_io_pcd_pcl.cpp)
  target_link_libraries(robus_pcd_pcl_tests PRIVATE robus_io robus_pcl GTest::gtest GTest::gtest_main)
  gtest_discover_tests(robus_pcd_pcl_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()

# igtl-test-client: the same libopenigtlink client as a program, for the CLI tests (not installed).
add_executable(igtl-test-client ${CMAKE_CURRENT_SOURCE_DIR}/igtl_test_client_main.cpp)
target_link_libraries(igtl-test-client PRIVATE ${OPENIGTLINK_LIBRARY} Eigen3::Eigen nlohmann_json::nlohmann_json)
# Not in bin/: every program there is a robus tool (tests/cli/common_options.sh checks them all).
set_target_properties(igtl-test-client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/test-bin)

# CLI tests: each tests/cli/*.sh is run with the bin and data directories.
file(GLOB ROBUS_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
list(FILTER ROBUS_CLI_TESTS EXCLUDE REGEX "/lib\\.sh$")
foreach(script ${ROBUS_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name}
    COMMAND bash ${script} ${CMAKE_BINARY_DIR}/bin ${CMAKE_SOURCE_DIR})
  set_tests_properties(cli.${name} PROPERTIES TIMEOUT 600)
endforeach()
