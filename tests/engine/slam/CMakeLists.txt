skinmap_test(skinmap_slam_tests
  SOURCES bundle_adjustment_test.cc covisibility_vote_test.cc epipolar_matching_test.cc map_descriptor_index_test.cc marker_scale_test.cc
          skin_map_file_test.cc surface_consistency_test.cc probe_contact_test.cc
          skin_slam_test.cc map_initializer_test.cc tracked_frame_stream_test.cc slam_frame_stream_test.cc
          frame_relocalization_test.cc simulated_slam_run.cc
  LIBS skinmap_slam skinmap_simulation)
