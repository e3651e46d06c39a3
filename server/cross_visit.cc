#include "server/cross_visit.h"

#include <map>

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/core/log.h"
#include "engine/io/poses_file.h"
#include "engine/io/session_bundle.h"
#include "engine/pipelines/relocalization.h"
#include "server/visit_alignment.h"
#include "server/volume_reframe.h"

namespace fs = std::filesystem;

namespace skinmap::server {
namespace {

storage::NewArtifact json_artifact(const fs::path& file, const std::string& kind, storage::BlobStore& blobs) {
  storage::NewArtifact a;
  a.kind = kind;
  a.name = file.filename().string();
  a.media_type = "application/json";
  a.blob = blobs.put_file(file);
  return a;
}

std::optional<fs::path> skin_map_artifact(JobRun& run, storage::Id job_id) {
  for (const storage::Artifact& a : run.storage->list_artifacts(run.job.clinic_id, job_id)) {
    if (a.name == "skin_map.bin") return run.blobs.path_of(a.blob_hash);
  }
  return std::nullopt;
}

PosesFile in_first_visit_frame(const PosesFile& poses, const Rigid3& first_from_this) {
  PosesFile out = poses;
  for (FramePose& f : out.frames) {
    if (f.world_from_camera) f.world_from_camera = first_from_this * *f.world_from_camera;
    if (f.world_from_image) f.world_from_image = first_from_this * *f.world_from_image;
  }
  return out;
}

}  // namespace

std::optional<MapOfVisit> find_visit_map(JobRun& run, const storage::Visit& visit,
                                         std::optional<storage::Id> map_visit_id) {
  const storage::Id clinic = run.job.clinic_id;
  for (const storage::SkinMapRecord& m : run.storage->list_skin_maps(clinic, visit.patient_id)) {
    if (map_visit_id ? m.visit_id != *map_visit_id : m.visit_id == visit.id) continue;
    const std::optional<storage::Visit> mapped = run.storage->get_visit(clinic, m.visit_id);
    if (!mapped) continue;
    if (!map_visit_id && mapped->visit_number >= visit.visit_number) continue;
    if (std::optional<fs::path> bin = skin_map_artifact(run, m.job_id)) return MapOfVisit{m.visit_id, *bin};
  }
  if (map_visit_id) {
    throw Error(ErrorKind::kInvalidArgument, "relocalize", "params.map_visit_id",
                "visit " + std::to_string(*map_visit_id) + " is not a visit of this patient with a skin map");
  }
  return std::nullopt;
}

void relocalize_into(JobRun& run, SessionBundle& bundle, const MapOfVisit& map, const fs::path& out) {
  // The engine reads MAP_DIR/skin_map.bin: a link to the stored blob, not a copy.
  const fs::path map_dir = run.work_dir / ("map-of-visit-" + std::to_string(map.visit_id));
  fs::create_directories(map_dir);
  fs::create_symlink(fs::absolute(map.skin_map_bin), map_dir / "skin_map.bin");
  RelocalizationOptions options;
  options.threads = run.threads;
  relocalize_session(bundle, map_dir, options, out, run.progress);
}

std::vector<storage::NewArtifact> align_to_first_visit(JobRun& run, SessionBundle& bundle, const storage::Visit& visit,
                                                       const fs::path& reconstruction_dir) {
  const std::optional<MapOfVisit> first = find_visit_map(run, visit, std::nullopt);
  if (!first) return {};
  const PosesFile own = read_poses_file(reconstruction_dir / "poses.json");
  if (own.scale != PoseScale::kMetric) {
    log(LogLevel::kWarning, "jobs.cross_visit_skipped",
        {{"job", run.job.id}, {"why", "this session's reconstruction is not metric"}});
    return {};
  }
  const fs::path out = run.work_dir / "first-visit";
  relocalize_into(run, bundle, *first, out);
  const PosesFile relocalized = read_poses_file(out / "poses.json");
  if (relocalized.scale != PoseScale::kMetric) {
    log(LogLevel::kWarning, "jobs.cross_visit_skipped",
        {{"job", run.job.id}, {"why", "the first visit's skin map is not metric"}});
    return {};
  }

  std::map<std::size_t, Rigid3> own_by_frame;
  for (const FramePose& f : own.frames) {
    if (f.tracked && f.world_from_camera) own_by_frame[f.index] = *f.world_from_camera;
  }
  std::vector<std::pair<Rigid3, Rigid3>> pairs;
  for (const FramePose& f : relocalized.frames) {
    auto it = own_by_frame.find(f.index);
    if (f.tracked && f.world_from_camera && it != own_by_frame.end()) pairs.emplace_back(*f.world_from_camera, it->second);
  }
  const std::optional<VisitAlignment> alignment = align_visits(pairs);
  if (!alignment) {
    throw Error(ErrorKind::kInvalidData, "cross-visit relocalization", "visit " + std::to_string(visit.id),
                "no frame of this session was both tracked and relocalized in the skin map of visit " +
                    std::to_string(first->visit_id));
  }

  storage::NewVisitTransform t;
  t.clinic_id = run.job.clinic_id;
  t.from_visit_id = visit.id;
  t.to_visit_id = first->visit_id;
  t.job_id = run.job.id;
  t.transform_json = nlohmann::json(alignment->first_from_this.to_row_major16()).dump();
  t.residual_mm = alignment->residual_mm;
  run.storage->put_visit_transform(t);

  const fs::path poses_path = run.work_dir / "first_visit_poses.json";
  write_poses_file(poses_path, in_first_visit_frame(own, alignment->first_from_this));
  nlohmann::json summary = nlohmann::json::parse(read_file_limited(out / "report.json", 64u << 20));
  summary["visit_alignment"] = {{"first_visit_id", first->visit_id},
                                {"T_firstworld_thisworld", alignment->first_from_this.to_row_major16()},
                                {"frames_paired", alignment->frames_paired},
                                {"frames_used", alignment->frames_used},
                                {"residual_mm", alignment->residual_mm},
                                {"rotation_spread_deg", alignment->rotation_spread_deg}};
  const fs::path report_path = run.work_dir / "first_visit_relocalization.json";
  write_file_atomically(report_path, summary.dump(2));
  std::vector<storage::NewArtifact> artifacts = {json_artifact(poses_path, "poses", run.blobs),
                                                 json_artifact(report_path, "report", run.blobs)};
  // The same voxels placed in the first visit's frame, so both visits reslice on one plane.
  if (fs::exists(reconstruction_dir / "volume.mha")) {
    const fs::path volume_path = run.work_dir / "first_visit_volume.mha";
    write_volume_mha(volume_path,
                     volume_in_frame(read_volume_mha(reconstruction_dir / "volume.mha"), alignment->first_from_this), true);
    storage::NewArtifact v;
    v.kind = "volume";
    v.name = volume_path.filename().string();
    v.media_type = "application/octet-stream";
    v.blob = run.blobs.put_file(volume_path);
    artifacts.push_back(std::move(v));
  }
  return artifacts;
}

}  // namespace skinmap::server
