skinmap_engine_library(skinmap_fusion
  SOURCES fusion_options.cc pose_fusion.cc probe_motion.cc regularity_image.cc sample_correlation.cc ultrasound_frames.cc
  PUBLIC skinmap_slam skinmap_io
  PRIVATE Ceres::ceres ${OpenCV_LIBS})
