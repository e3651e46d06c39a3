skinmap_test(skinmap_camera_tests
  SOURCES camera_model_test.cc
  LIBS skinmap_camera ${OpenCV_LIBS})
