// `skinmap relocalize`: every frame of a later session localised in an earlier skin map
// (thesis 2.4, 6.3.3). Each frame is first matched by descriptor retrieval against the
// whole map; frames the retrieval cannot place are tracked from the previous frame's
// pose by guided search. Per frame the thesis' precision and recall of the retrieved
// correspondences are reported (table 6.2).
#pragma once

#include <filesystem>

#include "engine/core/progress.h"
#include "engine/io/poses_file.h"
#include "engine/io/report_file.h"
#include "engine/io/session_bundle.h"
#include "engine/slam/slam_options.h"

namespace skinmap {

// A later visit is localised offline, frame by frame, so its retrieval can afford 4x
// the kd-tree leaves of skin SLAM's loop detection: nearer to the exact neighbours, it
// refuses more wrong ones (bench_slam at 8fab885, plane sweep relocalized in its own
// map: precision 0.888 -> 0.907 at the same recall).
//
// The covisibility vote drops correspondences on skin mapped away from the view; that
// bought ~2.5 points of precision at the same recall (bench_slam --seed 7|8|9, plane
// sweep in its own map: 0.907 -> 0.933, 0.899 -> 0.921, 0.890 -> 0.916), which pays for
// twice the query keypoints (below) at a stricter ratio of 0.77: recall 0.261 -> 0.287,
// 0.256 -> 0.282, 0.253 -> 0.273 at precision 0.932, 0.919, 0.914 (session 14).
inline RetrievalOptions relocalization_retrieval_defaults() {
  RetrievalOptions r;
  r.checks = 512;
  r.ratio = 0.77;
  r.vote.enabled = true;
  return r;
}

// A frame matched against the whole map finds more of its visible points among 5000
// keypoints than among skin SLAM's 2500 (within 2.5 px of a visible point's projection:
// 52% -> 66% of them, plane sweep, patient 7).
inline FeatureOptions relocalization_feature_defaults() {
  FeatureOptions f = slam_feature_defaults();
  f.sift.max_features = 5000;
  return f;
}

struct RelocalizationOptions {
  FeatureOptions features = relocalization_feature_defaults();
  RetrievalOptions retrieval = relocalization_retrieval_defaults();
  TrackingOptions tracking;
  // Track from the previous frame when retrieval fails (else such frames stay untracked).
  bool track_between_frames = true;
  int threads = 2;

  std::string check() const;
};

struct RelocalizationSummary {
  std::size_t frames = 0;
  std::size_t tracked = 0;
  std::size_t retrieved = 0;  // placed by retrieval alone
  bool metric = false;
  double mean_precision = 0.0;
  double mean_recall = 0.0;
  PosesFile poses;
  Report report;
};

// Reads MAP_DIR/skin_map.bin, writes OUT_DIR/poses.json (in the map's world frame) and
// OUT_DIR/report.json.
RelocalizationSummary relocalize_session(SessionBundle& bundle, const std::filesystem::path& map_dir,
                                         const RelocalizationOptions& options, const std::filesystem::path& out_dir,
                                         Progress& progress);

}  // namespace skinmap
