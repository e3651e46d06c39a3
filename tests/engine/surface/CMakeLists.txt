skinmap_test(skinmap_surface_tests
  SOURCES surface_test.cc phantom_volume_test.cc
  LIBS skinmap_surface)
