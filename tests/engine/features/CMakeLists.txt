skinmap_test(skinmap_features_tests
  SOURCES descriptor_matching_test.cc feature_extractor_test.cc grey_conversion_test.cc
    scale_marker_detector_test.cc feature_track_front_end_test.cc
    uncovered_regions_test.cc region_sift_test.cc
  LIBS skinmap_features skinmap_io skinmap_simulation ${OpenCV_LIBS})
