find_package(GTest REQUIRED)
include(GoogleTest)

# Real data from ../shared/data (see its PROVENANCE.md). Tests that need it skip with
# a message naming the folder when it is absent, as in a user's fresh clone.
set(SKINMAP_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "Folder holding data/ and spec/")

add_library(skinmap_test_support STATIC support/archive_builder.cc support/sample_session.cc
  support/shared_data.cc support/temp_dir.cc)
target_include_directories(skinmap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(skinmap_test_support PRIVATE
  SKINMAP_SHARED_DIR_DEFAULT="${SKINMAP_SHARED_DIR}")
target_link_libraries(skinmap_test_support PUBLIC GTest::gtest skinmap_io
  PRIVATE LibArchive::LibArchive skinmap_warnings)

# One executable per engine folder keeps link time low; ctest still sees every test.
function(skinmap_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} skinmap_test_support GTest::gtest_main
                        skinmap_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "SKINMAP_BINARY=$<TARGET_FILE:skinmap>")
endfunction()

add_subdirectory(engine)
add_subdirectory(storage)
add_subdirectory(server)
add_subdirectory(tools)
add_subdirectory(web)
