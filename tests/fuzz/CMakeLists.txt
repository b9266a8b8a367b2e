# libFuzzer targets, one per parser (tests/fuzz.sh configures them: clang,
# every library built with -fsanitize=fuzzer-no-link,address,undefined; each
# target links -fsanitize=fuzzer). Only what the parsers need is built: the
# GL and render libraries are not.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "CUBISM_FUZZ needs clang for libFuzzer (CMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
endif()

# An installation config is checked against the styles, presets and inputs:
# its source and the session helpers it calls (sizes), the mapping model and
# the stream URL check it reads with, without the app's GL side.
add_library(cubism_fuzz_install_config STATIC ${CMAKE_SOURCE_DIR}/app/install_config.cpp ${CMAKE_SOURCE_DIR}/app/session.cpp
            ${CMAKE_SOURCE_DIR}/render/mapping.cpp ${CMAKE_SOURCE_DIR}/render/stream_url.cpp)
target_compile_definitions(cubism_fuzz_install_config PRIVATE CUBISM_RECORDINGS_DIR="${CUBISM_RECORDINGS_DIR}")
target_link_libraries(cubism_fuzz_install_config PUBLIC cubism_controllers cubism_live cubism_capture
                      PRIVATE PkgConfig::TOMLPP)

set(CUBISM_FUZZ_TARGETS shard_set control_log bindings presets install_config frame_times input_uri midi osc hid)
foreach(name ${CUBISM_FUZZ_TARGETS})
  add_executable(fuzz_${name} ${name}_fuzz.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_shard_set PRIVATE cubism_live)
target_link_libraries(fuzz_control_log PRIVATE cubism_controllers)
target_link_libraries(fuzz_bindings PRIVATE cubism_controllers)
target_link_libraries(fuzz_presets PRIVATE cubism_controllers)
target_link_libraries(fuzz_install_config PRIVATE cubism_fuzz_install_config)
target_link_libraries(fuzz_frame_times PRIVATE cubism_capture)
target_link_libraries(fuzz_input_uri PRIVATE cubism_capture)
target_link_libraries(fuzz_midi PRIVATE cubism_controllers)
target_link_libraries(fuzz_osc PRIVATE cubism_controllers)
target_link_libraries(fuzz_hid PRIVATE cubism_controllers)

# `ninja fuzz`: every target.
list(TRANSFORM CUBISM_FUZZ_TARGETS PREPEND fuzz_ OUTPUT_VARIABLE fuzz_executables)
add_custom_target(fuzz DEPENDS ${fuzz_executables})
