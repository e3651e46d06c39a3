// Skin SLAM results in the spec's output types: poses.json entries and report.json.
#pragma once

#include "engine/geometry/rigid3.h"
#include "engine/io/poses_file.h"
#include "engine/io/report_file.h"
#include "engine/io/session.h"
#include "engine/slam/skin_slam.h"

namespace skinmap {

struct FusionResult;

PosesFile slam_poses(const SlamResult& slam, const Session& session);
// With `fusion`, `slam` carries the fused poses (apply_fused_poses) and the report says,
// per frame, whether the pose was fused and what each energy term saw.
Report slam_report(const SlamResult& slam, const FusionResult* fusion = nullptr);

}  // namespace skinmap
