cmake_minimum_required(VERSION 3.18)
# C is enabled because Debian's PCL config pulls in VTK, whose MPI target needs it.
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

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 CONFIG QUIET)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(ZLIB REQUIRED)
find_package(Open3D REQUIRED)
# Debian's mujoco::mujoco target names a missing include directory (/usr/include/libqhull_r):
# link the library directly; its headers are in /usr/include/mujoco.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_library(URDFDOM_MODEL_LIBRARY urdfdom_model REQUIRED)  # URDF parsing of the robot model
find_package(Threads REQUIRED)
# Recording: OpenIGTLink (headers in /usr/include/openigtlink) and hiredis.
find_library(OPENIGTLINK_LIBRARY OpenIGTLink REQUIRED)
find_library(HIREDIS_LIBRARY hiredis REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)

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

file(GLOB_RECURSE ROBUS_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lib/*.cpp)
add_library(robus STATIC ${ROBUS_LIB_SOURCES} ${ROBUS_SCHEMA_CPP} ${ROBUS_ROBOT_CPP})
target_include_directories(robus PUBLIC ${CMAKE_SOURCE_DIR}/lib ${CMAKE_BINARY_DIR}/generated)
target_include_directories(robus SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(robus PUBLIC ${HDF5_DEFINITIONS})
target_link_libraries(robus PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES} ${OpenCV_LIBS} ZLIB::ZLIB Threads::Threads Open3D::Open3D ${MUJOCO_LIBRARY} ${URDFDOM_MODEL_LIBRARY}
  ${OPENIGTLINK_LIBRARY} ${HIREDIS_LIBRARY})
if(TARGET CLI11::CLI11)
  target_link_libraries(robus PUBLIC CLI11::CLI11)
endif()

# One executable per tools/<name>.cpp; the binary is named after the file.
file(GLOB ROBUS_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/*.cpp)
set(ROBUS_TOOLS "")
foreach(src ${ROBUS_TOOL_SOURCES})
  get_filename_component(tool ${src} NAME_WE)
  add_executable(${tool} ${src})
  target_link_libraries(${tool} PRIVATE robus)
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
