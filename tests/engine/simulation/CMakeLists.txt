skinmap_test(skinmap_simulation_tests
  SOURCES simulation_test.cc probe_hairs_test.cc
  LIBS skinmap_simulation ${OpenCV_LIBS})
