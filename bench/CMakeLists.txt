# Benchmarks: each writes bench/results/<name>.json (figures, machine, git revision)
# and regenerates bench/results/README.md. They are not tests: run them with
# bench/run.sh. Every benchmark measures a baseline in the same run, because these
# machines are shared and noisy.
add_library(skinmap_bench_harness STATIC harness/bench_report.cc harness/timing.cc)
target_include_directories(skinmap_bench_harness PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(skinmap_bench_harness PUBLIC SKINMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(skinmap_bench_harness PUBLIC skinmap_core PRIVATE skinmap_warnings)

function(skinmap_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE skinmap_bench_harness ${ARG_LIBS} skinmap_warnings)
endfunction()

skinmap_bench(bench_bundle_read SOURCES bundle_read_bench.cc
  LIBS skinmap_io LibArchive::LibArchive ${OpenCV_LIBS})

skinmap_bench(bench_compound SOURCES compound_bench.cc LIBS skinmap_volume)
skinmap_bench(bench_compound_memory SOURCES compound_memory_bench.cc LIBS skinmap_volume)
skinmap_bench(bench_compound_phantom SOURCES compound_phantom_bench.cc LIBS skinmap_surface skinmap_volume skinmap_slam)

skinmap_bench(bench_simulate SOURCES simulate_bench.cc LIBS skinmap_simulation)

skinmap_bench(bench_homography SOURCES homography_bench.cc LIBS skinmap_estimators ${OpenCV_LIBS})
skinmap_bench(bench_frontend SOURCES frontend_bench.cc LIBS skinmap_planar skinmap_simulation)
skinmap_bench(bench_marker SOURCES marker_bench.cc LIBS skinmap_features skinmap_simulation skinmap_io)
skinmap_bench(bench_planar SOURCES planar_bench.cc LIBS skinmap_planar skinmap_simulation)
skinmap_bench(bench_slam SOURCES slam_bench.cc LIBS skinmap_slam skinmap_simulation skinmap_io)
skinmap_bench(bench_fusion SOURCES fusion_bench.cc LIBS skinmap_fusion skinmap_simulation)
skinmap_bench(bench_us_calibration SOURCES us_calibration_bench.cc LIBS skinmap_calibration skinmap_simulation)

skinmap_bench(bench_server SOURCES bench_server.cc ${PROJECT_SOURCE_DIR}/tests/server/http_client.cc
  LIBS skinmap_storage skinmap_io Boost::headers)
add_dependencies(bench_server skinmap)
target_compile_definitions(bench_server PRIVATE SKINMAP_BINARY_DEFAULT="$<TARGET_FILE:skinmap>")

# `bench_all` builds every benchmark (bench/run.sh).
get_property(skinmap_bench_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
list(FILTER skinmap_bench_targets INCLUDE REGEX "^bench_")
add_custom_target(bench_all DEPENDS ${skinmap_bench_targets})
