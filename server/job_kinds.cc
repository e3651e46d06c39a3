#include "server/job_kinds.h"

#include "engine/core/error.h"
#include "engine/io/session_bundle.h"
#include "engine/pipelines/reconstruction.h"
#include "server/cross_visit.h"
#include "server/skin_map_records.h"

namespace fs = std::filesystem;

namespace skinmap::server {
namespace {

std::string method_of(const nlohmann::json& params) {
  return params.contains("method") && params["method"].is_string() ? params["method"].get<std::string>() : "auto";
}

storage::NewArtifact artifact_for(const fs::path& file, storage::BlobStore& blobs) {
  const std::string name = file.filename().string();
  const std::string ext = file.extension().string();
  storage::NewArtifact a;
  a.name = name;
  a.kind = name == "poses.json"    ? "poses"
           : name == "report.json" ? "report"
           : name.rfind("skin_map", 0) == 0 ? "skin_map"
           : ext == ".mha"         ? "volume"
           : (ext == ".stl" || ext == ".vtp" || ext == ".vti") ? "surface"
                                                                : "other";
  a.media_type = ext == ".json" ? "application/json" : ext == ".png" ? "image/png" : "application/octet-stream";
  a.blob = blobs.put_file(file);
  return a;
}

storage::Visit visit_of(const JobRun& run) {
  std::optional<storage::Visit> visit = run.storage->get_visit(run.job.clinic_id, run.session.visit_id);
  if (!visit) throw Error(ErrorKind::kInvalidData, "run job", "session", "the session's visit no longer exists");
  return *visit;
}

SessionBundle open_bundle(JobRun& run) {
  BundleOptions bundle_options;
  bundle_options.scratch_dir = run.work_dir;
  bundle_options.decode_images = false;  // decoded in full when the upload was accepted
  return SessionBundle::open(run.bundle, bundle_options, run.progress);
}

std::vector<storage::NewArtifact> artifacts_of(const fs::path& out, JobRun& run) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(out)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<storage::NewArtifact> artifacts;
  for (const fs::path& f : files) {
    run.progress.check_cancelled();
    artifacts.push_back(artifact_for(f, run.blobs));
  }
  return artifacts;
}

}  // namespace

JobKind reconstruct_job_kind() {
  JobKind kind;
  kind.name = "reconstruct";
  kind.check_params = [](const nlohmann::json& params) -> std::string {
    if (!params.is_object()) return "params: must be an object";
    for (const auto& [key, value] : params.items()) {
      if (key != "method") return "params." + key + ": unknown parameter (reconstruct takes method)";
    }
    if (params.contains("method")) {
      if (!params["method"].is_string()) return "params.method: must be a string";
      const std::string m = params["method"];
      if (m != "auto" && m != "planar" && m != "slam") return "params.method: must be auto, planar or slam";
    }
    return "";
  };
  kind.run = [](JobRun& run) {
    SessionReconstructionOptions options;
    const std::string method = method_of(run.params);
    options.method = method == "planar" ? ReconstructionMethod::kPlanar
                     : method == "slam" ? ReconstructionMethod::kSlam
                                        : ReconstructionMethod::kAuto;
    options.volume.threads = run.threads;
    SessionBundle bundle = open_bundle(run);
    const fs::path out = run.work_dir / "out";
    const ReconstructionSummary summary = reconstruct_session(bundle, options, out, run.progress);
    if (summary.tracked == 0) {
      throw Error(ErrorKind::kInvalidData, "reconstruct", "session " + std::to_string(run.session.id),
                  "no frame could be tracked (" + summary.method + " method, " + std::to_string(summary.frames) +
                      " frames)");
    }
    std::vector<storage::NewArtifact> artifacts = artifacts_of(out, run);
    const storage::Visit visit = visit_of(run);
    if (fs::exists(out / "skin_map.bin")) {
      storage::NewSkinMap map = skin_map_record(out / "skin_map.bin", run.blobs);
      map.clinic_id = run.job.clinic_id;
      map.patient_id = visit.patient_id;
      map.visit_id = visit.id;
      map.job_id = run.job.id;
      run.storage->put_skin_map(map);
      for (storage::NewArtifact& a : align_to_first_visit(run, bundle, visit, out)) artifacts.push_back(std::move(a));
    }
    return artifacts;
  };
  return kind;
}

JobKind relocalize_job_kind() {
  JobKind kind;
  kind.name = "relocalize";
  kind.check_params = [](const nlohmann::json& params) -> std::string {
    if (!params.is_object()) return "params: must be an object";
    for (const auto& [key, value] : params.items()) {
      if (key != "map_visit_id") return "params." + key + ": unknown parameter (relocalize takes map_visit_id)";
    }
    if (params.contains("map_visit_id") && !params["map_visit_id"].is_number_integer()) {
      return "params.map_visit_id: must be an integer visit id";
    }
    return "";
  };
  kind.run = [](JobRun& run) {
    const storage::Visit visit = visit_of(run);
    std::optional<storage::Id> map_visit;
    if (run.params.contains("map_visit_id")) map_visit = run.params["map_visit_id"].get<storage::Id>();
    const std::optional<MapOfVisit> map = find_visit_map(run, visit, map_visit);
    if (!map) {
      throw Error(ErrorKind::kInvalidArgument, "relocalize", "visit " + std::to_string(visit.id),
                  "the patient has no earlier visit with a skin map (reconstruct one with the slam method first)");
    }
    SessionBundle bundle = open_bundle(run);
    const fs::path out = run.work_dir / "out";
    relocalize_into(run, bundle, *map, out);
    return artifacts_of(out, run);
  };
  return kind;
}

}  // namespace skinmap::server
