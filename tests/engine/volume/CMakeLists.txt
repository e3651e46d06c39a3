skinmap_test(skinmap_volume_tests
  SOURCES compounder_test.cc plus_input_test.cc plus_peer_test.cc
  LIBS skinmap_volume)
