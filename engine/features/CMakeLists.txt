skinmap_engine_library(skinmap_features
  SOURCES contrast_enhancement.cc descriptor_matching.cc feature_extractor.cc grey_conversion.cc
    feature_study.cc scale_marker_detector.cc feature_track_front_end.cc
    uncovered_regions.cc region_sift.cc
  PUBLIC skinmap_camera skinmap_estimators skinmap_io ${OpenCV_LIBS})
