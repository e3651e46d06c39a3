#include "engine/features/uncovered_regions.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

// One track at the centre of every 64 px cell (the last row is 32 px high) whose
// centre satisfies `keep`.
std::vector<cv::Point2f> grid_tracks(bool (*keep)(float x, float y)) {
  std::vector<cv::Point2f> tracks;
  for (int row = 0; row < 8; ++row) {
    const float y = row * 64.0f + (row == 7 ? 16.0f : 32.0f);
    for (float x = 32; x < 640; x += 64)
      if (keep(x, y)) tracks.emplace_back(x, y);
  }
  return tracks;
}

UncoveredRegionOptions one_per_cell() {
  UncoveredRegionOptions options;
  options.cell_px = 64;
  options.min_tracks_per_cell = 1;
  return options;
}

TEST(UncoveredRegions, TheStripNewSkinEntersIsTheOnlyRegion) {
  // The view moved left: the tracks of the right-most 128 px column left the image.
  const auto tracks = grid_tracks([](float x, float) { return x < 512; });
  const std::vector<cv::Rect> regions = uncovered_regions(tracks, {640, 480}, one_per_cell());
  ASSERT_EQ(regions.size(), 1u);
  EXPECT_EQ(regions[0], cv::Rect(512, 0, 128, 480));
  EXPECT_DOUBLE_EQ(area_fraction(regions, {640, 480}), 0.2);
}

TEST(UncoveredRegions, PatchesWhereTracksDiedAreFoundApart) {
  // A glare and a hair: two patches of dead tracks in a well-covered view.
  const auto tracks = grid_tracks([](float x, float y) {
    const bool glare = x > 128 && x < 256 && y > 128 && y < 256;
    const bool hair = x > 448 && y > 320 && y < 384;
    return !glare && !hair;
  });
  const std::vector<cv::Rect> regions = uncovered_regions(tracks, {640, 480}, one_per_cell());
  ASSERT_EQ(regions.size(), 2u);
  EXPECT_EQ(regions[0], cv::Rect(128, 128, 128, 128));
  EXPECT_EQ(regions[1], cv::Rect(448, 320, 192, 64));
}

TEST(UncoveredRegions, CellsClipToTheImageAndThinCellsCount) {
  UncoveredRegionOptions options = one_per_cell();
  options.min_tracks_per_cell = 2;  // one track a cell is now too thin everywhere
  options.whole_image_fraction = 1.0;
  const auto tracks = grid_tracks([](float, float) { return true; });
  const std::vector<cv::Rect> regions = uncovered_regions(tracks, {640, 480}, options);
  ASSERT_EQ(regions.size(), 1u);
  EXPECT_EQ(regions[0], cv::Rect(0, 0, 640, 480));
}

TEST(UncoveredRegions, MostlyUncoveredSearchesTheWholeImageAtOnce) {
  const auto tracks = grid_tracks([](float x, float y) { return x < 128 && y < 128; });
  const std::vector<cv::Rect> regions = uncovered_regions(tracks, {640, 480}, one_per_cell());
  ASSERT_EQ(regions.size(), 1u);
  EXPECT_EQ(regions[0], cv::Rect(0, 0, 640, 480));
  EXPECT_TRUE(uncovered_regions(grid_tracks([](float, float) { return true; }), {640, 480}, one_per_cell()).empty());
}

TEST(UncoveredRegions, AgainstTheKeyframeOnlyNewSkinAndLostTracksAreSearched) {
  const UncoveredRegionOptions options = one_per_cell();
  // The keyframe: one track a cell, but none on a barren patch and four on a cell of
  // rich skin.
  auto keyframe = grid_tracks([](float x, float y) { return !(x > 256 && x < 384 && y > 128 && y < 256); });
  for (int k = 0; k < 3; ++k) keyframe.emplace_back(100.0f + k, 420.0f);
  const std::vector<int> counts = cell_counts(keyframe, {640, 480}, options);
  // Now: the view moved 64 px left, so the skin did too; the rich cell lost three of
  // its four tracks.
  std::vector<cv::Point2f> now;
  for (const cv::Point2f& p : keyframe)
    if (p.x >= 64 && !(p.y == 420.0f && p.x > 99.5f)) now.emplace_back(p.x - 64, p.y);
  const std::vector<cv::Rect> regions = uncovered_regions(now, {640, 480}, counts, {-64, 0}, options);
  ASSERT_EQ(regions.size(), 2u);
  EXPECT_EQ(regions[0], cv::Rect(576, 0, 64, 480));  // the new skin on the right
  EXPECT_EQ(regions[1], cv::Rect(0, 384, 64, 64));   // the rich cell, moved
  // Without the keyframe the barren patch (the four cells, moved) is searched again,
  // and the rich cell's last track hides its loss.
  EXPECT_NEAR(area_fraction(uncovered_regions(now, {640, 480}, options), {640, 480}) - area_fraction(regions, {640, 480}),
              3 * 64 * 64 / (640.0 * 480.0), 1e-12);
}

TEST(UncoveredRegions, BadOptionsAreNamed) {
  UncoveredRegionOptions options;
  options.cell_px = 4;
  EXPECT_NE(options.check().find("cell_px"), std::string::npos);
  options = {};
  options.min_tracks_per_cell = 0;
  EXPECT_NE(options.check().find("min_tracks_per_cell"), std::string::npos);
  options = {};
  options.whole_image_fraction = 0.0;
  EXPECT_NE(options.check().find("whole_image_fraction"), std::string::npos);
  options = {};
  options.lost_fraction = 1.5;
  EXPECT_NE(options.check().find("lost_fraction"), std::string::npos);
  EXPECT_TRUE(UncoveredRegionOptions{}.check().empty());
}

}  // namespace
}  // namespace skinmap
