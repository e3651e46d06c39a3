skinmap_engine_library(skinmap_calibration
  SOURCES camera_calibration.cc board_pose.cc wall_line_extraction.cc ultrasound_calibration.cc
    single_wall_measurement.cc single_wall_bundle.cc
  PUBLIC skinmap_geometry skinmap_camera ${OpenCV_LIBS}
  PRIVATE Ceres::ceres)
