skinmap_engine_library(skinmap_estimators
  SOURCES homography.cc ransac_options.cc relative_pose.cc
  PUBLIC skinmap_geometry
  PRIVATE ${OpenCV_LIBS})
