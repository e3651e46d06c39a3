add_executable(skinmap main.cc terminal_progress.cc validate_command.cc)
target_link_libraries(skinmap PRIVATE skinmap_io CLI11::CLI11 skinmap_warnings)
