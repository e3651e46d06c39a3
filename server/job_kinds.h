// The job kinds this server runs, each calling one engine pipeline.
//   reconstruct: reconstruct_session() -> poses.json, report.json, volume.mha, skin_map.bin
//     (+ any other outputs). The skin map also fills the visit's skin_maps row; when the
//     patient has an earlier mapped visit, the session is then relocalized against the
//     first one (cross_visit.h): first_visit_poses.json, first_visit_relocalization.json
//     and a visit_transforms row.
//   relocalize: relocalize_session() against the skin map of params.map_visit_id (default:
//     the patient's earliest earlier mapped visit) -> poses.json, report.json in that
//     visit's world frame.
#pragma once

#include "server/job_runner.h"

namespace skinmap::server {

JobKind reconstruct_job_kind();
JobKind relocalize_job_kind();

}  // namespace skinmap::server
