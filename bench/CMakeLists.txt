# Benchmarks (`make bench`): per-stage CPU work with Google Benchmark, the
# render path end to end through the session, the controls and an
# installation's scene changes, at any output size.
find_package(benchmark REQUIRED)

add_executable(stages_bench stages_bench.cpp)
target_link_libraries(stages_bench PRIVATE cubism_app benchmark::benchmark opencv_core)
target_compile_definitions(stages_bench PRIVATE CUBISM_RECORDINGS_DIR="${CUBISM_RECORDINGS_DIR}"
                           CUBISM_LARGE_CLIP="${CMAKE_CURRENT_BINARY_DIR}/street-1280x720.mp4")

add_executable(end_to_end_bench end_to_end_bench.cpp)
target_link_libraries(end_to_end_bench PRIVATE cubism_app nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_definitions(end_to_end_bench PRIVATE CUBISM_RECORDINGS_DIR="${CUBISM_RECORDINGS_DIR}")

add_executable(controls_bench controls_bench.cpp)
target_link_libraries(controls_bench PRIVATE cubism_app nlohmann_json::nlohmann_json PkgConfig::LIBLO CLI11::CLI11)

add_executable(installation_bench installation_bench.cpp)
target_link_libraries(installation_bench PRIVATE cubism_app nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_definitions(installation_bench PRIVATE CUBISM_RECORDINGS_DIR="${CUBISM_RECORDINGS_DIR}")

add_executable(output_bench output_bench.cpp)
target_link_libraries(output_bench PRIVATE cubism_app nlohmann_json::nlohmann_json CLI11::CLI11)
# Style switches live: request to ready for every ordered pair of styles.
add_executable(switch_bench switch_bench.cpp)
target_link_libraries(switch_bench PRIVATE cubism_live cubism_capture benchmark::benchmark)
target_compile_definitions(switch_bench PRIVATE CUBISM_RECORDINGS_DIR="${CUBISM_RECORDINGS_DIR}")
# The audio analysis per 512-sample block, on the audio thread's side.
add_executable(audio_bench audio_bench.cpp)
target_link_libraries(audio_bench PRIVATE cubism_audio benchmark::benchmark)
# The frame loop's interval with sound in (live --audio-in jack --tempo audio) and without, through a JACK server.
add_executable(audio_live_bench audio_live_bench.cpp)
target_link_libraries(audio_live_bench PRIVATE cubism_app nlohmann_json::nlohmann_json PkgConfig::JACK CLI11::CLI11)
target_compile_definitions(audio_live_bench PRIVATE CUBISM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The output mapping's pass at 1920x1080: the identity, docs/mapping.toml, a 16x9 bezier mesh.
add_executable(mapping_bench mapping_bench.cpp)
target_link_libraries(mapping_bench PRIVATE cubism_app benchmark::benchmark)
target_compile_definitions(mapping_bench PRIVATE CUBISM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# --stream-out on loopback: the link's latency, the frame loop's interval with and without, a frame through a show.
add_executable(stream_bench stream_bench.cpp)
target_link_libraries(stream_bench PRIVATE cubism_app nlohmann_json::nlohmann_json CLI11::CLI11)
