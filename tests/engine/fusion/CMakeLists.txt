skinmap_test(skinmap_fusion_tests
  SOURCES pose_fusion_test.cc sample_correlation_test.cc
  LIBS skinmap_fusion skinmap_simulation)
