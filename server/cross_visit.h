// Cross-visit relocalization (issue 8): a session of a patient with an earlier visit is
// relocalized against the skin map of the patient's first mapped visit, the
// visit-to-visit transform is stored (visit_transforms, see visit_alignment.h for the
// method) and the session's poses are re-expressed in the first visit's world frame.
#pragma once

#include <filesystem>
#include <optional>
#include <vector>

#include "server/job_runner.h"

namespace skinmap {
class SessionBundle;
}

namespace skinmap::server {

struct MapOfVisit {
  storage::Id visit_id = 0;
  std::filesystem::path skin_map_bin;  // the blob of the visit's skin_map.bin artifact
};

// The skin map of `map_visit_id`, or when not given of the patient's earliest visit
// before `visit` that has one. Throws Error(kInvalidArgument) when `map_visit_id` is not
// a mapped visit of the same patient; nothing when no earlier visit is mapped.
std::optional<MapOfVisit> find_visit_map(JobRun& run, const storage::Visit& visit,
                                         std::optional<storage::Id> map_visit_id);

// Relocalizes `bundle` into `map`; OUT gets poses.json and report.json in the map's frame.
void relocalize_into(JobRun& run, SessionBundle& bundle, const MapOfVisit& map, const std::filesystem::path& out);

// The follow-up of a reconstruct job whose outputs are in `reconstruction_dir`: stores
// the transform (from this visit to the first) and returns the artifacts
// first_visit_poses.json, first_visit_relocalization.json and first_visit_volume.mha
// (volume.mha's voxels placed in the first visit's frame). Empty when the patient has
// no earlier mapped visit or this session is not metric.
std::vector<storage::NewArtifact> align_to_first_visit(JobRun& run, SessionBundle& bundle, const storage::Visit& visit,
                                                       const std::filesystem::path& reconstruction_dir);

}  // namespace skinmap::server
