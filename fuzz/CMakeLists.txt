# libFuzzer harnesses of robus's readers of outside data (docs/fuzzing.md). Configured only with
# -DROBUS_BUILD_FUZZERS=ON and clang; the top CMakeLists.txt then compiles every layer with
# -fsanitize=address,undefined -fsanitize=fuzzer-no-link, and each harness here links
# -fsanitize=fuzzer. Only the layers the harnesses include are built (the others, and the tools,
# are left out of `all`).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "ROBUS_BUILD_FUZZERS needs clang (libFuzzer): configure a separate build "
                      "directory with CC=clang CXX=clang++ (docs/fuzzing.md)")
endif()

foreach(layer ${ROBUS_LAYERS})
  get_target_property(kind robus_${layer} TYPE)
  if(kind STREQUAL "STATIC_LIBRARY")
    set_target_properties(robus_${layer} PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endforeach()
foreach(tool ${ROBUS_TOOLS})
  set_target_properties(${tool} PROPERTIES EXCLUDE_FROM_ALL ON)
endforeach()

# Seeds: the fixtures of examples/ and tests/data/ a harness reads (collected at configure time
# into the build directory: nothing large is copied into git), plus the small hand-made seeds in
# fuzz/seeds/<harness>/ for formats no fixture has.
set(ROBUS_FUZZ_SEEDS_pcd "")
set(ROBUS_FUZZ_SEEDS_ply_cloud "")
set(ROBUS_FUZZ_SEEDS_ply_mesh "")
set(ROBUS_FUZZ_SEEDS_image_file examples/plus/NwirePhantomFreehandReconstructed.mha)
set(ROBUS_FUZZ_SEEDS_plus_sequence examples/plus/TransformInterpolationTest.igs.mha)
set(ROBUS_FUZZ_SEEDS_plus_config examples/plus/*.xml)
set(ROBUS_FUZZ_SEEDS_urdf examples/robots/*.urdf)
set(ROBUS_FUZZ_SEEDS_scan_config examples/scan-config*.json)
set(ROBUS_FUZZ_SEEDS_path_json examples/paths/*.json)
set(ROBUS_FUZZ_SEEDS_calibration "")
set(ROBUS_FUZZ_SEEDS_ribs examples/ribs/*.json)
set(ROBUS_FUZZ_SEEDS_annotations "")
set(ROBUS_FUZZ_SEEDS_forces_csv "")
set(ROBUS_FUZZ_SEEDS_session_h5 examples/session_small.h5)
set(ROBUS_FUZZ_SEEDS_image_set examples/images/*.png tests/data/dhash/*.jpg)
set(ROBUS_FUZZ_SEEDS_netft_rdt "")
set(ROBUS_FUZZ_SEEDS_igtl "")
set(ROBUS_FUZZ_SEEDS_sai_value "")
set(ROBUS_FUZZ_SEEDS_crop_box "")

file(GLOB ROBUS_FUZZ_HARNESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/harness_*.cpp)
set(ROBUS_FUZZERS "")
foreach(src ${ROBUS_FUZZ_HARNESS_SOURCES})
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "^harness_" "" harness ${stem})
  set(target fuzz_${harness})
  add_executable(${target} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/libfuzzer_main.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # The layers the harness includes, as a tool's; every harness uses core (fuzz_support.h).
  robus_link_included_layers(${target} ${src})
  target_link_libraries(${target} PRIVATE robus_core)
  if(harness STREQUAL "igtl")
    target_link_libraries(${target} PRIVATE ${OPENIGTLINK_LIBRARY})
  endif()
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  list(APPEND ROBUS_FUZZERS ${target})

  set(seeds ${CMAKE_BINARY_DIR}/fuzz-seeds/${harness})
  file(MAKE_DIRECTORY ${seeds})
  set(found "")
  foreach(pattern ${ROBUS_FUZZ_SEEDS_${harness}})
    file(GLOB matches ${CMAKE_SOURCE_DIR}/${pattern})
    list(APPEND found ${matches})
  endforeach()
  file(GLOB own ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${harness}/*)
  list(APPEND found ${own})
  if(found)
    file(COPY ${found} DESTINATION ${seeds})
  endif()
  # The smoke run: a fixed budget on the seeds, new inputs kept in the build directory (never in
  # the source tree). A crash, leak, sanitizer report or escaped exception fails the test.
  set(corpus ${CMAKE_BINARY_DIR}/fuzz-corpus/${harness})
  file(MAKE_DIRECTORY ${corpus})
  add_test(NAME fuzz.smoke.${harness}
    COMMAND ${target} -max_total_time=${ROBUS_FUZZ_SMOKE_SECONDS} -seed=1 -rss_limit_mb=2048 -timeout=20
            -artifact_prefix=${CMAKE_BINARY_DIR}/fuzz-artifacts/${harness}- ${corpus} ${seeds})
  # Third-party leaks suppressed as in the sanitized suite (scripts/sanitizers/lsan.supp); libhdf5
  # has no frame pointers, so its frames are seen only with the slow unwinder (session_h5).
  set(fuzz_env "LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/scripts/sanitizers/lsan.supp:print_suppressions=0")
  if(harness STREQUAL "session_h5")
    list(APPEND fuzz_env "ASAN_OPTIONS=fast_unwind_on_malloc=0")
  endif()
  set_tests_properties(fuzz.smoke.${harness} PROPERTIES TIMEOUT 300 LABELS fuzz ENVIRONMENT "${fuzz_env}")
endforeach()
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz-artifacts)
add_custom_target(fuzzers DEPENDS ${ROBUS_FUZZERS})
