# Runs the real skinmap executable as a user or a script would.
skinmap_test(skinmap_cli_tests
  SOURCES run_command.cc terminal_progress_test.cc validate_command_test.cc calibrate_command_test.cc
    reconstruct_command_test.cc features_command_test.cc simulate_command_test.cc compound_command_test.cc clinic_command_test.cc reslice_command_test.cc
    ${PROJECT_SOURCE_DIR}/tools/skinmap/terminal_progress.cc
  LIBS skinmap_io skinmap_storage)
add_dependencies(skinmap_cli_tests skinmap)
target_compile_definitions(skinmap_cli_tests PRIVATE SKINMAP_BINARY_DEFAULT="$<TARGET_FILE:skinmap>")
