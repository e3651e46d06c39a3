cmake_minimum_required(VERSION 3.25)
project(SkinMap VERSION 0.1.0 LANGUAGES CXX)

# Release by default: every figure in the README and bench/ is measured on this build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SKINMAP_BUILD_TESTS "Build the test suite" ON)
option(SKINMAP_BUILD_BENCH "Build the benchmarks" ON)
option(SKINMAP_WERROR "Treat compiler warnings as errors" OFF)

include(cmake/Ccache.cmake)
include(cmake/Warnings.cmake)
include(cmake/Dependencies.cmake)

# Layers, bottom to top. A target may link only to targets listed before it:
#   engine (core -> geometry -> camera -> io -> ...)   vision and imaging, no HTTP, no SQL
#   storage                                            persistence, no vision
#   server                                             wires engine and storage to HTTP
#   tools/skinmap                                      the command line
add_subdirectory(engine)
add_subdirectory(storage)
add_subdirectory(server)
add_subdirectory(tools)

if(SKINMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SKINMAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
