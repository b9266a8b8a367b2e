# One GoogleTest executable per *_test.cpp. GL tests run on llvmpipe with one
# rasteriser thread each, so `ctest -j2` keeps to the machine's two cores.
find_package(GTest REQUIRED)
file(GLOB TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# The tests that need an optional feature (CUBISM_WITH_*): built only when it is on.
set(CUBISM_TESTS_NEEDING_LIBCAMERA camera_test capture_test)
set(CUBISM_TESTS_NEEDING_V4L2 camera_test capture_test installation_test outputs_test)
set(CUBISM_TESTS_NEEDING_JACK audio_test audio_live_test render_audio_test midi_jack_test feedback_test cli_test)
set(CUBISM_TESTS_NEEDING_HID hid_test controls_test cli_test audio_modulation_test)
set(CUBISM_TESTS_NEEDING_OSC allocation_test audio_live_test controls_test feedback_test forward_test input_bank_test
    render_audio_test cli_test)
foreach(feature ${CUBISM_FEATURES})
  if(NOT CUBISM_WITH_${feature})
    foreach(name ${CUBISM_TESTS_NEEDING_${feature}})
      list(REMOVE_ITEM TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
    endforeach()
  endif()
endforeach()
foreach(source ${TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cpp)
  target_link_libraries(${name} PRIVATE cubism_app GTest::gtest GTest::gtest_main opencv_core opencv_imgproc
                        opencv_imgcodecs)
  target_compile_definitions(${name} PRIVATE CUBISM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}"
                             CUBISM_BINARY="$<TARGET_FILE:cubism>")
  add_dependencies(${name} cubism)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "LP_NUM_THREADS=1" TIMEOUT 300)
endforeach()

# Per-test settings; a test left out (its feature off) has none.
if(TARGET camera_test)
  target_link_libraries(camera_test PRIVATE PkgConfig::TURBOJPEG)  # the fake camera encodes its MJPEG frames
endif()
target_link_libraries(control_monitor_test PRIVATE X11)  # closes the performer's window as a window manager does
target_link_libraries(several_outputs_test PRIVATE X11)  # reads the outputs' windows back, closes one

# MIDI end to end needs a JACK server: a fixture starts one (dummy backend,
# its own server name) before midi_jack_test and stops it by its pid after.
if(CUBISM_WITH_JACK)
  set(JACK_PIDFILE ${CMAKE_CURRENT_BINARY_DIR}/jackd.pid)
  add_test(NAME jack_server_start COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/jack_server.sh start ${JACK_PIDFILE})
  add_test(NAME jack_server_stop COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/jack_server.sh stop ${JACK_PIDFILE})
  set_tests_properties(jack_server_start PROPERTIES FIXTURES_SETUP jack ENVIRONMENT "JACK_DEFAULT_SERVER=cubism-jack")
  set_tests_properties(jack_server_stop PROPERTIES FIXTURES_CLEANUP jack)
endif()
if(TARGET midi_jack_test)
  target_link_libraries(midi_jack_test PRIVATE PkgConfig::RTMIDI)
  set_tests_properties(midi_jack_test PROPERTIES FIXTURES_REQUIRED jack
                       ENVIRONMENT "LP_NUM_THREADS=1;JACK_DEFAULT_SERVER=cubism-jack")
endif()
# Feedback to controllers: OSC on loopback, MIDI through the same JACK server, OSCQuery over HTTP.
if(TARGET forward_test)
  target_link_libraries(forward_test PRIVATE PkgConfig::LIBLO Ableton::Link)  # ForwardLink: two sessions
endif()
if(TARGET feedback_test)
  target_link_libraries(feedback_test PRIVATE PkgConfig::RTMIDI PkgConfig::LIBLO)
  set_tests_properties(feedback_test PROPERTIES FIXTURES_REQUIRED jack
                       ENVIRONMENT "LP_NUM_THREADS=1;JACK_DEFAULT_SERVER=cubism-jack")
endif()

# The long installation run (about 40 s) starts first, beside the others, not after them.
set_tests_properties(installation_soak_test PROPERTIES COST 1000)

# The allocation test prints the call stacks of what it finds: with the executable's own symbols.
if(TARGET allocation_test)
  target_link_options(allocation_test PRIVATE -rdynamic)
endif()

# Ableton Link: a real ableton::Link object (never enabled: no discovery in a test).
target_link_libraries(link_test PRIVATE Ableton::Link)
# The audio layer: generated signals through the analysis, and sound in through the same JACK server
# (a test client plays a kick track into the input's port).
if(TARGET audio_test)
  target_link_libraries(audio_test PRIVATE PkgConfig::JACK)
  set_tests_properties(audio_test PROPERTIES FIXTURES_REQUIRED jack
                       ENVIRONMENT "LP_NUM_THREADS=1;JACK_DEFAULT_SERVER=cubism-jack")
endif()
# Sound into live (--audio-in jack, --tempo audio): a JACK server of the binary's own (tests/jack_server.hpp
# starts one named after its pid when JACK_DEFAULT_SERVER is not set), so no other test's client meets its
# cubism:audio_in port.
if(TARGET audio_live_test)
  target_link_libraries(audio_live_test PRIVATE PkgConfig::JACK)
endif()
# Sound offline and recorded (render --audio, live --record-audio), and a live show that heard the kick track
# through a JACK server of the binary's own (tests/jack_server.hpp), replayed.
if(TARGET render_audio_test)
  target_link_libraries(render_audio_test PRIVATE PkgConfig::JACK)
endif()
# The installed program (tests/install_test.sh): `cmake --install` into a temporary prefix, the prefix
# moved, the moved program run from another folder; its man page and bash completion checked against
# what the program lists.
add_test(NAME install_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(install_test PROPERTIES TIMEOUT 300 ENVIRONMENT "LP_NUM_THREADS=1")

# Every command line of README.md, docs/guide.md and docs/formats.md, run short in a temporary folder
# (tests/docs_commands_test.py: the lines not run are listed there with their reasons), their options
# checked against the program's --help, and formats.md's examples against what the program prints.
# Needs an X server (tests/run_suite.sh starts one; else it starts its own Xvfb). About 2 minutes on a
# loaded 2-core machine, so it starts early. In a sanitizer build (make check) only the checks run.
# The system's python3 (the script needs only its standard library), else the first one found.
find_program(DOCS_COMMANDS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT DOCS_COMMANDS_PYTHON)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  set(DOCS_COMMANDS_PYTHON ${Python3_EXECUTABLE})
endif()
set(DOCS_COMMANDS_MODE "")
if("${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELWITHDEBINFO} ${CMAKE_CXX_FLAGS_DEBUG}" MATCHES "-fsanitize")
  set(DOCS_COMMANDS_MODE --checks-only)
endif()
add_test(NAME docs_commands_test
         COMMAND ${DOCS_COMMANDS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs_commands_test.py ${DOCS_COMMANDS_MODE}
                 $<TARGET_FILE:cubism> ${CMAKE_SOURCE_DIR})
set_tests_properties(docs_commands_test PROPERTIES TIMEOUT 600 COST 900 ENVIRONMENT "LP_NUM_THREADS=1")
