skinmap_test(skinmap_geometry_tests
  SOURCES rigid3_test.cc rotation_test.cc sim3_test.cc trajectory_error_test.cc
  LIBS skinmap_geometry)
