# Use ccache when it is installed: a clean CI clone still rebuilds, but local rebuilds
# and repeated CI runs on the same machine become cheap.
find_program(SKINMAP_CCACHE ccache)
if(SKINMAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${SKINMAP_CCACHE}")
  message(STATUS "ccache: ${SKINMAP_CCACHE}")
endif()
