skinmap_test(skinmap_volume_tests
  SOURCES compounder_test.cc compounder_order_test.cc compounder_packed_test.cc plus_input_test.cc plus_peer_test.cc clip_mask_test.cc row_runs_test.cc stick_fill_test.cc leave_out_test.cc
  LIBS skinmap_volume)
