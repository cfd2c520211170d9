cmake_minimum_required(VERSION 3.18)
cmake_policy(SET CMP0057 NEW)  # if(... IN_LIST ...)
# C is enabled because FindHDF5's C component compiles a C test program (checked: with CXX alone
# the configure fails there); PCL's config, once the vision layer uses it, also needs it (VTK's MPI).
project(robus VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ROBUS_BUILD_TESTS "Build the GoogleTest suites and CLI tests" ON)
option(ROBUS_BUILD_BENCH "Build the Google Benchmark programs" ON)
# libFuzzer harnesses (fuzz/, docs/fuzzing.md): needs clang; every layer is then compiled with
# ASan+UBSan and fuzzer coverage, so use a build directory of its own.
option(ROBUS_BUILD_FUZZERS "Build the libFuzzer harnesses of the readers (clang only)" OFF)
set(ROBUS_FUZZ_SMOKE_SECONDS 10 CACHE STRING "Budget of each harness's ctest smoke run (s)")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
# calib3d and aruco (contrib, in Debian's libopencv-dev): the vision layer's stereo calibration.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d aruco)
find_package(ZLIB REQUIRED)
find_package(Open3D REQUIRED)
# PCL: PCD reading and writing (io) and the cloud stages of cloud2mesh (mesh). Its config pulls in
# VTK, whose MPI target needs the C language (enabled above).
find_package(PCL 1.10 REQUIRED COMPONENTS common io filters sample_consensus segmentation features search kdtree)
# Debian's mujoco::mujoco target names a missing include directory (/usr/include/libqhull_r):
# link the library directly; its headers are in /usr/include/mujoco.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_library(URDFDOM_MODEL_LIBRARY urdfdom_model REQUIRED)  # URDF parsing of the robot model
find_library(TINYXML2_LIBRARY tinyxml2 REQUIRED)  # PLUS configuration XML (lib/volume/plus_config.cpp)
find_package(Threads REQUIRED)
# The OpenMP runtime only (robus compiles nothing with -fopenmp): cloud2mesh sets the thread count
# of the OpenMP regions inside Open3D and PCL.
find_package(OpenMP REQUIRED COMPONENTS CXX)
# Recording: OpenIGTLink (headers in /usr/include/openigtlink) and hiredis.
find_library(OPENIGTLINK_LIBRARY OpenIGTLink REQUIRED)
find_library(HIREDIS_LIBRARY hiredis REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)
if(ROBUS_BUILD_FUZZERS)
  # Every layer: AddressSanitizer, UndefinedBehaviorSanitizer (any report aborts, so libFuzzer
  # keeps the input) and libFuzzer's coverage instrumentation without its main.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fsanitize=fuzzer-no-link
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# ROBUS_SANITIZE: a comma-separated list of GCC/Clang sanitizers ("address,undefined", "thread",
# ...) applied to every target of the build, libraries, tools, tests and benchmarks alike
# (docs/testing.md). -O1 with line tables keeps the reports' stacks readable at a bearable speed (it comes after
# the build type's -O3, so it wins); UBSan does not recover, so that a finding fails its test
# instead of only printing. Third-party libraries stay uninstrumented (Debian's builds).
set(ROBUS_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined or thread (empty: none)")
# Line tables (-g1) are all a report's stack needs (function, file, line); full debug info (-g)
# makes the sanitized build 1.7x slower to compile and its objects 3.5x larger (measured on
# lib/volume/lesion_segmentation.cpp: 42 s / 16 MB against 25 s / 4.6 MB), for a debugger only.
set(ROBUS_SANITIZE_DEBUG_INFO "-g1" CACHE STRING "Debug-info flag of a sanitized build (-g1 line tables, -g for a debugger)")
if(ROBUS_SANITIZE)
  string(REPLACE "," ";" robus_sanitizers "${ROBUS_SANITIZE}")
  foreach(sanitizer ${robus_sanitizers})
    if(NOT sanitizer MATCHES "^(address|undefined|thread|leak)$")
      message(FATAL_ERROR "ROBUS_SANITIZE: unknown sanitizer '${sanitizer}' (address, undefined, thread, leak)")
    endif()
  endforeach()
  if("thread" IN_LIST robus_sanitizers AND ("address" IN_LIST robus_sanitizers OR "leak" IN_LIST robus_sanitizers))
    message(FATAL_ERROR "ROBUS_SANITIZE: thread cannot be combined with address or leak")
  endif()
  add_compile_options(-fsanitize=${ROBUS_SANITIZE} -fno-omit-frame-pointer -O1 ${ROBUS_SANITIZE_DEBUG_INFO})
  add_link_options(-fsanitize=${ROBUS_SANITIZE})
  if("undefined" IN_LIST robus_sanitizers)
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
  # Eigen 3.4 stops trusting glibc's 16-byte malloc alignment when __SANITIZE_ADDRESS__ is defined
  # and then frees dynamic objects with its own offset-header free; memory that the uninstrumented
  # libraries (PCL, KDL) allocated with plain malloc would be freed through that path (a false
  # heap-buffer-overflow). Give the sanitized code the libraries' view of Eigen's allocator.
  if("address" IN_LIST robus_sanitizers)
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
  message(STATUS "robus: sanitizers ${ROBUS_SANITIZE}")
endif()

configure_file(lib/core/version.h.in ${CMAKE_BINARY_DIR}/generated/robus_version.h @ONLY)

# JSON Schemas are compiled into the library (lib/io/json_schema.cpp looks them up by name).
file(GLOB ROBUS_SCHEMAS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/schemas/*.schema.json)
set(ROBUS_SCHEMA_CPP ${CMAKE_BINARY_DIR}/generated/robus_schemas.cpp)
add_custom_command(OUTPUT ${ROBUS_SCHEMA_CPP}
  COMMAND ${CMAKE_COMMAND} -DSCHEMA_DIR=${CMAKE_SOURCE_DIR}/schemas -DOUT=${ROBUS_SCHEMA_CPP}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_schemas.cmake
  DEPENDS ${ROBUS_SCHEMAS} ${CMAKE_SOURCE_DIR}/cmake/embed_schemas.cmake
  COMMENT "Embedding JSON schemas")

# The default robot of the arm-facing tools (examples/robots/panda_arm.urdf), compiled in.
set(ROBUS_ROBOT_CPP ${CMAKE_BINARY_DIR}/generated/robus_default_robot.cpp)
add_custom_command(OUTPUT ${ROBUS_ROBOT_CPP}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_SOURCE_DIR}/examples/robots/panda_arm.urdf -DOUT=${ROBUS_ROBOT_CPP}
          -DNAME=default_robot_urdf -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/examples/robots/panda_arm.urdf ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding the default robot")

# ---- lib/: one library target per layer (cmake/layers.cmake says which layers each may use;
# docs/architecture.md shows it). A layer links PUBLIC what its headers show, PRIVATE the rest.
include(cmake/layers.cmake)
set(ROOT ${CMAKE_SOURCE_DIR})
include(cmake/check_layers.cmake)  # configure fails on an include against the layering

# robus_layer(NAME [SOURCES extra...] [PUBLIC deps...] [PRIVATE deps...]): lib/NAME/*.cpp as
# the static library robus_NAME (an INTERFACE library when the layer has headers only). Layer
# dependencies are given by layer name and must be allowed by cmake/layers.cmake.
function(robus_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lib/${name}/*.cpp)
  list(APPEND sources ${L_SOURCES})
  set(target robus_${name})
  foreach(kind PUBLIC PRIVATE)
    set(libs_${kind} "")
    foreach(dep ${L_${kind}})
      if(dep IN_LIST ROBUS_LAYERS)
        if(NOT dep IN_LIST ROBUS_LAYER_ALLOWED_${name})
          message(FATAL_ERROR "layer ${name} may not link layer ${dep} (cmake/layers.cmake)")
        endif()
        list(APPEND libs_${kind} robus_${dep})
      else()
        list(APPEND libs_${kind} ${dep})
      endif()
    endforeach()
  endforeach()
  if(sources)
    add_library(${target} STATIC ${sources})
    target_include_directories(${target} PUBLIC ${CMAKE_SOURCE_DIR}/lib)
    target_link_libraries(${target} PUBLIC ${libs_PUBLIC} PRIVATE ${libs_PRIVATE})
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${CMAKE_SOURCE_DIR}/lib)
    target_link_libraries(${target} INTERFACE ${libs_PUBLIC})
  endif()
endfunction()

add_library(robus_hdf5 INTERFACE)  # HDF5's C++ API as a target (its CMake variables are not one)
target_include_directories(robus_hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(robus_hdf5 INTERFACE ${HDF5_DEFINITIONS})
target_link_libraries(robus_hdf5 INTERFACE ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
add_library(robus_pcl INTERFACE)  # PCL as a target, its headers as system headers (no warnings)
target_include_directories(robus_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_compile_definitions(robus_pcl INTERFACE ${PCL_DEFINITIONS})
target_link_libraries(robus_pcl INTERFACE ${PCL_LIBRARIES})
add_library(robus_opencv INTERFACE)
target_include_directories(robus_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(robus_opencv INTERFACE ${OpenCV_LIBS})
set(ROBUS_CLI11 "")
if(TARGET CLI11::CLI11)
  set(ROBUS_CLI11 CLI11::CLI11)
endif()

robus_layer(core PUBLIC nlohmann_json::nlohmann_json Eigen3::Eigen ${ROBUS_CLI11} PRIVATE robus_hdf5 Threads::Threads)
target_include_directories(robus_core PRIVATE ${CMAKE_BINARY_DIR}/generated)  # robus_version.h
robus_layer(io SOURCES ${ROBUS_SCHEMA_CPP} PUBLIC core robus_hdf5 Eigen3::Eigen PRIVATE ZLIB::ZLIB robus_pcl)
robus_layer(image PUBLIC robus_opencv nlohmann_json::nlohmann_json PRIVATE core io)
robus_layer(force PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE core io)
robus_layer(mesh PUBLIC io PRIVATE core Open3D::Open3D robus_pcl ${OpenMP_CXX_LIBRARIES})
robus_layer(vision PUBLIC io robus_opencv nlohmann_json::nlohmann_json Eigen3::Eigen PRIVATE core volume)
robus_layer(robot SOURCES ${ROBUS_ROBOT_CPP} PUBLIC Eigen3::Eigen PRIVATE core ${MUJOCO_LIBRARY} ${URDFDOM_MODEL_LIBRARY})
robus_layer(plan PUBLIC io mesh robus_opencv PRIVATE core)
robus_layer(control PUBLIC robot PRIVATE core ${MUJOCO_LIBRARY})
robus_layer(arm PUBLIC Eigen3::Eigen)
robus_layer(sai PUBLIC arm nlohmann_json::nlohmann_json PRIVATE core ${HIREDIS_LIBRARY})
robus_layer(ribs PUBLIC mesh robus_opencv PRIVATE core io plan)
robus_layer(volume PUBLIC io PRIVATE core image robus_opencv ${TINYXML2_LIBRARY})
robus_layer(record PUBLIC io PRIVATE core image arm robus_opencv ZLIB::ZLIB Threads::Threads
            ${OPENIGTLINK_LIBRARY} ${HIREDIS_LIBRARY})
robus_layer(scan PUBLIC arm control image io ribs robot PRIVATE core force mesh plan volume)
robus_layer(sim PUBLIC arm io robot robus_opencv PRIVATE core image mesh ${MUJOCO_LIBRARY})
# The report page's script and style, compiled in (lib/report/page.js, page.css).
set(ROBUS_REPORT_ASSETS "")
foreach(asset js css)
  set(out ${CMAKE_BINARY_DIR}/generated/robus_report_page_${asset}.cpp)
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_SOURCE_DIR}/lib/report/page.${asset} -DOUT=${out}
            -DNAME=report_page_${asset} -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
    DEPENDS ${CMAKE_SOURCE_DIR}/lib/report/page.${asset} ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
    COMMENT "Embedding the report page's ${asset}")
  list(APPEND ROBUS_REPORT_ASSETS ${out})
endforeach()
robus_layer(report SOURCES ${ROBUS_REPORT_ASSETS} PUBLIC io nlohmann_json::nlohmann_json Eigen3::Eigen PRIVATE core)
robus_layer(bench PUBLIC arm record robot sai scan sim PRIVATE core robus_opencv Threads::Threads)

# Every layer, for the tests and benchmarks.
add_library(robus INTERFACE)
foreach(layer ${ROBUS_LAYERS})
  target_link_libraries(robus INTERFACE robus_${layer})
endforeach()

# robus_included_layers(OUT files...): the layer targets (robus_<layer>) that the files include
# ("layer/header.h"), and those that the local headers they include ("name.h", beside the file)
# include in turn.
function(robus_included_layers out)
  set(layers "")
  foreach(src ${ARGN})
    get_filename_component(dir ${src} DIRECTORY)
    file(STRINGS ${src} lines REGEX "^#include \"[a-z0-9_/]+\\.h\"")
    foreach(line ${lines})
      string(REGEX REPLACE "^#include \"([a-z0-9_/]+\\.h)\".*" "\\1" header "${line}")
      if(header MATCHES "^([a-z0-9_]+)/" AND CMAKE_MATCH_1 IN_LIST ROBUS_LAYERS)
        list(APPEND layers robus_${CMAKE_MATCH_1})
      elseif(NOT header MATCHES "/" AND EXISTS ${dir}/${header})
        robus_included_layers(local ${dir}/${header})
        list(APPEND layers ${local})
      endif()
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES layers)
  set(${out} ${layers} PARENT_SCOPE)
endfunction()

# robus_link_included_layers(TARGET SOURCE): TARGET links the layers SOURCE includes; the tools
# and the fuzz harnesses are linked so.
function(robus_link_included_layers target src)
  robus_included_layers(layers ${src})
  target_link_libraries(${target} PRIVATE ${layers})
endfunction()

# One executable per tools/<name>.cpp; the binary is named after the file. A tool links the
# layers it includes.
file(GLOB ROBUS_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/*.cpp)
set(ROBUS_TOOLS "")
foreach(src ${ROBUS_TOOL_SOURCES})
  get_filename_component(tool ${src} NAME_WE)
  add_executable(${tool} ${src})
  robus_link_included_layers(${tool} ${src})
  set_target_properties(${tool} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  list(APPEND ROBUS_TOOLS ${tool})
endforeach()
install(TARGETS ${ROBUS_TOOLS} RUNTIME DESTINATION bin)

if(ROBUS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ROBUS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(ROBUS_BUILD_FUZZERS)
  if(NOT ROBUS_BUILD_TESTS)
    enable_testing()  # the smoke runs (fuzz/CMakeLists.txt) are ctest tests
  endif()
  add_subdirectory(fuzz)
endif()
