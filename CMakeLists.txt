# Cubism: a live video instrument built on the space-time video cube.
# One library target per folder; calls go as docs/architecture.md draws them:
# app -> {capture, live, render, controllers, audio}, render -> live, controllers -> live, live -> capture,
# audio -> capture.
cmake_minimum_required(VERSION 3.22)
project(cubism VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glfw3 REQUIRED)
find_package(glm REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)

set(CUBISM_RECORDINGS_DIR "${CMAKE_SOURCE_DIR}/recordings")

# Optional features, each ON (the complete instrument, as CI builds it). OFF
# builds without the library (its package is not looked for), e.g. for a
# render server: the module keeps its header and compiles an "unavailable"
# body (a *_unavailable.cpp, or #if CUBISM_WITH_X in its .cpp) that refuses
# with one line, "this cubism was built without X (CUBISM_WITH_X=OFF)".
# `cubism --version` lists what is built in and what is left out.
option(CUBISM_WITH_LIBCAMERA "libcamera cameras (libcamera:N inputs)" ON)
option(CUBISM_WITH_V4L2 "V4L2 cameras (v4l2: inputs) and the v4l2loopback output (--v4l2-out)" ON)
option(CUBISM_WITH_JACK "libjack: the audio input's own JACK port (--audio-in jack), MIDI through JACK" ON)
option(CUBISM_WITH_HID "HID controllers through hidapi (bindings' hid = ...)" ON)
option(CUBISM_WITH_OSC "OSC through liblo (--osc-port, --osc-feedback) and OSCQuery through libmicrohttpd" ON)
set(CUBISM_FEATURES LIBCAMERA V4L2 JACK HID OSC)
set(CUBISM_ALL_FEATURES ON)
foreach(feature ${CUBISM_FEATURES})
  if(CUBISM_WITH_${feature})
    set(CUBISM_WITH_${feature}_VALUE 1)
  else()
    set(CUBISM_WITH_${feature}_VALUE 0)
    set(CUBISM_ALL_FEATURES OFF)
  endif()
endforeach()
# Each option reaches only the sources that read it (CUBISM_WITH_X=0|1), so
# another choice recompiles them alone.
function(cubism_feature_sources feature)
  set_property(SOURCE ${ARGN} APPEND PROPERTY COMPILE_DEFINITIONS CUBISM_WITH_${feature}=${CUBISM_WITH_${feature}_VALUE})
endfunction()
# Of a module's two bodies, the one the option chooses: `real` when ON, `unavailable` when OFF.
macro(cubism_choose_body sources feature real unavailable)
  if(CUBISM_WITH_${feature})
    list(REMOVE_ITEM ${sources} ${CMAKE_SOURCE_DIR}/${unavailable})
  else()
    foreach(file ${real})
      list(REMOVE_ITEM ${sources} ${CMAKE_SOURCE_DIR}/${file})
    endforeach()
  endif()
endmacro()

# capture: where frames come from. Knows nothing of styles.
file(GLOB CAPTURE_SOURCES CONFIGURE_DEPENDS capture/*.cpp)
cubism_choose_body(CAPTURE_SOURCES LIBCAMERA capture/libcamera_source.cpp capture/libcamera_unavailable.cpp)
cubism_choose_body(CAPTURE_SOURCES V4L2 "capture/v4l2_source.cpp;capture/v4l2_system.cpp" capture/v4l2_unavailable.cpp)
add_library(cubism_capture STATIC ${CAPTURE_SOURCES})
target_include_directories(cubism_capture PUBLIC ${CMAKE_SOURCE_DIR})
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavcodec libavformat libavutil libswscale)
target_link_libraries(cubism_capture PUBLIC Threads::Threads PRIVATE opencv_core opencv_imgproc
                      PkgConfig::TURBOJPEG PkgConfig::FFMPEG)
if(CUBISM_WITH_LIBCAMERA)
  pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
  target_link_libraries(cubism_capture PRIVATE PkgConfig::LIBCAMERA)
endif()

# live: the instrument's core, no GL.
file(GLOB LIVE_SOURCES CONFIGURE_DEPENDS live/*.cpp live/styles/*.cpp)
add_library(cubism_live STATIC ${LIVE_SOURCES})
target_link_libraries(cubism_live PUBLIC cubism_capture glm::glm PRIVATE opencv_core opencv_imgproc opencv_video nlohmann_json::nlohmann_json)
target_link_libraries(cubism_live PRIVATE spdlog::spdlog)  # live/log.cpp

# controllers: devices to parameter changes and actions. Writes to live, no GL.
file(GLOB CONTROLLERS_SOURCES CONFIGURE_DEPENDS controllers/*.cpp)
add_library(cubism_controllers STATIC ${CONTROLLERS_SOURCES})
pkg_check_modules(RTMIDI REQUIRED IMPORTED_TARGET rtmidi)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(ALSA REQUIRED IMPORTED_TARGET alsa)
find_package(AbletonLink REQUIRED)  # Ableton Link (header-only, asio): controllers/link_tempo.cpp
target_link_libraries(cubism_controllers PUBLIC cubism_live nlohmann_json::nlohmann_json
                      PRIVATE PkgConfig::RTMIDI PkgConfig::TOMLPP PkgConfig::ALSA Ableton::Link)
if(CUBISM_WITH_OSC)
  pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
  pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)  # OSCQuery's HTTP server
  target_link_libraries(cubism_controllers PRIVATE PkgConfig::LIBLO PkgConfig::MICROHTTPD)
endif()
if(CUBISM_WITH_HID)
  pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
  target_link_libraries(cubism_controllers PRIVATE PkgConfig::HIDAPI)
endif()
if(CUBISM_WITH_JACK)  # MIDI through JACK (controllers/midi_input.cpp) and the audio input's own port
  pkg_check_modules(JACK REQUIRED IMPORTED_TARGET jack)
  target_link_libraries(cubism_controllers PRIVATE PkgConfig::JACK)
endif()
cubism_feature_sources(OSC controllers/osc_server.cpp controllers/osc_feedback.cpp controllers/oscquery_server.cpp)
cubism_feature_sources(HID controllers/hid_input.cpp)
cubism_feature_sources(JACK controllers/midi_input.cpp)
# The shipped presets (presets/): installed under share/cubism/presets; the
# program finds them beside itself (bin/../share/...), else, run from the
# build tree, in the source folder.
include(GNUInstallDirs)
file(RELATIVE_PATH CUBISM_SHIPPED_PRESETS_RELATIVE "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}"
     "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/cubism/presets")
set_property(SOURCE controllers/presets.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  CUBISM_SOURCE_PRESETS_DIR="${CMAKE_SOURCE_DIR}/presets"
  CUBISM_SHIPPED_PRESETS_RELATIVE="${CUBISM_SHIPPED_PRESETS_RELATIVE}")

# audio: sound in (RtAudio's devices, a JACK port of its own through libjack) and its
# analysis (aubio); sound files through FFmpeg's libraries. -> capture (the reconnect back-off).
file(GLOB AUDIO_SOURCES CONFIGURE_DEPENDS audio/*.cpp)
add_library(cubism_audio STATIC ${AUDIO_SOURCES})
pkg_check_modules(RTAUDIO REQUIRED IMPORTED_TARGET rtaudio)
pkg_check_modules(AUBIO REQUIRED IMPORTED_TARGET aubio)
pkg_check_modules(SWRESAMPLE REQUIRED IMPORTED_TARGET libswresample)
target_link_libraries(cubism_audio PUBLIC cubism_capture
                      PRIVATE PkgConfig::RTAUDIO PkgConfig::AUBIO PkgConfig::ALSA PkgConfig::FFMPEG PkgConfig::SWRESAMPLE)
if(CUBISM_WITH_JACK)
  target_link_libraries(cubism_audio PRIVATE PkgConfig::JACK)
endif()
cubism_feature_sources(JACK audio/audio_input.cpp)

# shaders: GLSL files embedded into the binary at build time.
file(GLOB SHADER_FILES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/shaders/*.vert ${CMAKE_SOURCE_DIR}/shaders/*.frag ${CMAKE_SOURCE_DIR}/shaders/*.glsl)
set(EMBEDDED_SHADERS_CPP ${CMAKE_BINARY_DIR}/generated/embedded_shaders.cpp)
string(REPLACE ";" "|" SHADER_FILE_LIST "${SHADER_FILES}")
add_custom_command(
  OUTPUT ${EMBEDDED_SHADERS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${EMBEDDED_SHADERS_CPP} -DFILES=${SHADER_FILE_LIST}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_shaders.cmake
  DEPENDS ${SHADER_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_shaders.cmake
  COMMENT "Embedding shaders"
  VERBATIM)

# render: OpenGL contexts, frame ring, renderer, outputs.
file(GLOB RENDER_SOURCES CONFIGURE_DEPENDS render/*.cpp)
add_library(cubism_render STATIC ${RENDER_SOURCES} ${EMBEDDED_SHADERS_CPP})
target_compile_definitions(cubism_render PUBLIC GL_GLEXT_PROTOTYPES)
target_link_libraries(cubism_render PUBLIC cubism_live OpenGL::OpenGL OpenGL::EGL glfw PkgConfig::IMGUI
                      PRIVATE opencv_core opencv_imgproc opencv_imgcodecs PkgConfig::FFMPEG)
cubism_feature_sources(V4L2 render/v4l2_output.cpp)

# app: the command line and the frame loops that wire the layers together.
file(GLOB APP_SOURCES CONFIGURE_DEPENDS app/*.cpp)
list(FILTER APP_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(cubism_app STATIC ${APP_SOURCES})
target_compile_definitions(cubism_app PUBLIC
  CUBISM_VERSION="${PROJECT_VERSION}" CUBISM_RECORDINGS_DIR="${CUBISM_RECORDINGS_DIR}")
target_link_libraries(cubism_app PUBLIC cubism_render cubism_controllers cubism_audio cubism_live cubism_capture nlohmann_json::nlohmann_json)
foreach(feature ${CUBISM_FEATURES})
  cubism_feature_sources(${feature} app/build_info.cpp)  # `cubism --version` lists them
endforeach()

add_executable(cubism app/main.cpp)
target_link_libraries(cubism PRIVATE cubism_app CLI11::CLI11)
include(cmake/packaging.cmake)

enable_testing()
add_subdirectory(tests)
# The benchmarks measure the complete instrument (OSC floods, sound in through JACK, the loopback output).
if(CUBISM_ALL_FEATURES)
  add_subdirectory(bench)
endif()

# libFuzzer targets for the parsers (tests/fuzz), built by `make fuzz` in a clang build of their own.
option(CUBISM_FUZZ "build the libFuzzer targets in tests/fuzz (clang only)" OFF)
if(CUBISM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
