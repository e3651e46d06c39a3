// A small valid session written with SessionWriter, the starting point of the
// malformed-bundle corpus: each test breaks one thing and checks the exact problem.
#pragma once

#include <filesystem>

#include "engine/io/session.h"

namespace skinmap::testing {

// The header of the small session: 64x48 camera, 40x50 ultrasound at 0.1 mm, marker.
Session small_session_header();

// Writes a session of `frames` frames (textured camera images, speckle-like ultrasound)
// with ground truth into `dir`, and returns it.
Session write_small_session(const std::filesystem::path& dir, int frames = 3);

}  // namespace skinmap::testing
