# Tests that start the real `skinmap serve` process and talk HTTP/WebSocket to it, and
# the check of api/ against the routes the server registers.
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)

skinmap_test(skinmap_server_tests
  SOURCES http_client.cc server_process.cc platform_fixture.cc ${PROJECT_SOURCE_DIR}/tests/tools/run_command.cc
    server_api_test.cc server_jobs_test.cc server_isolation_test.cc server_crash_test.cc server_cross_visit_test.cc
    server_realignment_test.cc server_ws_ticket_test.cc visit_alignment_test.cc volume_reframe_test.cc
  LIBS skinmap_server skinmap_storage skinmap_io)
add_dependencies(skinmap_server_tests skinmap)
target_compile_definitions(skinmap_server_tests PRIVATE SKINMAP_BINARY_DEFAULT="$<TARGET_FILE:skinmap>"
  SKINMAP_API_DIR="${PROJECT_SOURCE_DIR}/api")

skinmap_test(skinmap_api_tests
  SOURCES yaml_json.cc openapi_test.cc
  LIBS skinmap_server PkgConfig::YAML)
target_compile_definitions(skinmap_api_tests PRIVATE SKINMAP_API_DIR="${PROJECT_SOURCE_DIR}/api")
