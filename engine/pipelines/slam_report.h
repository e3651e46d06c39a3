// Skin SLAM results in the spec's output types: poses.json entries and report.json.
#pragma once

#include "engine/geometry/rigid3.h"
#include "engine/io/poses_file.h"
#include "engine/io/report_file.h"
#include "engine/io/session.h"
#include "engine/slam/skin_slam.h"

namespace skinmap {

PosesFile slam_poses(const SlamResult& slam, const Session& session);
Report slam_report(const SlamResult& slam);

}  // namespace skinmap
