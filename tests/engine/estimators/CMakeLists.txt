skinmap_test(skinmap_estimators_tests
  SOURCES absolute_pose_test.cc homography_test.cc relative_pose_test.cc
  LIBS skinmap_estimators skinmap_camera ${OpenCV_LIBS})
