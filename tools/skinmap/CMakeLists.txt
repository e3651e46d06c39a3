add_executable(skinmap main.cc terminal_progress.cc validate_command.cc simulate_command.cc calibrate_command.cc compound_command.cc reslice_command.cc reconstruct_command.cc relocalize_command.cc features_command.cc serve_command.cc clinic_command.cc)
target_link_libraries(skinmap PRIVATE skinmap_io skinmap_simulation skinmap_calibration skinmap_pipelines skinmap_volume skinmap_surface skinmap_storage skinmap_server CLI11::CLI11 skinmap_warnings)
target_compile_definitions(skinmap PRIVATE SKINMAP_WEB_DIR="${PROJECT_SOURCE_DIR}/web/dist")
