skinmap_engine_library(skinmap_estimators
  SOURCES absolute_pose.cc homography.cc ransac_options.cc relative_pose.cc triangulation.cc
  PUBLIC skinmap_geometry
  PRIVATE ${OpenCV_LIBS})
