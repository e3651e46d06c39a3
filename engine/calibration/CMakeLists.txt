skinmap_engine_library(skinmap_calibration
  SOURCES camera_calibration.cc
  PUBLIC skinmap_geometry ${OpenCV_LIBS})
