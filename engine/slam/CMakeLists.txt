skinmap_engine_library(skinmap_slam
  SOURCES bundle_adjustment.cc covisibility_vote.cc frame_feature_stream.cc frame_tracker.cc epipolar_matching.cc guided_matching.cc loop_closure.cc
          map_descriptor_index.cc map_extension.cc map_initializer.cc marker_scale.cc marker_skin_surface.cc pose_refinement.cc probe_contact.cc
          skin_map.cc skin_map_file.cc skin_slam.cc slam_options.cc surface_consistency.cc tracked_frame_stream.cc
  PUBLIC skinmap_features skinmap_estimators skinmap_io
  PRIVATE Ceres::ceres ${OpenCV_LIBS})
