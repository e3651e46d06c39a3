// Where an image lacks live tracks: the rectangles a keyframe needs to search.
//
// Between keyframes the view moves a little, so most of the image still holds the
// tracks the flow carried; only the skin that came into view and the patches where
// tracks died need new points. Searching only those rectangles is what makes a
// keyframe cheap (SIFT's cost grows with the area it analyses).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

namespace skinmap {

struct UncoveredRegionOptions {
  // Cells of this side (pixels), row-major, the last row and column clipped.
  int cell_px = 48;
  // Without a keyframe to compare with: a cell holding fewer tracks is uncovered.
  int min_tracks_per_cell = 1;
  // Against the last keyframe: a cell is uncovered when the skin it now sees was out
  // of the keyframe's view, or now holds fewer than this fraction of the tracks it
  // held then. Skin where the keyframe's search found nothing is not searched again
  // (it is the same skin, a little shifted).
  double lost_fraction = 0.5;
  // Above this fraction of the image uncovered, one rectangle for the whole image
  // (fewer, larger searches cost less than many small ones).
  double whole_image_fraction = 0.6;

  std::string check() const;
};

// Tracks per cell, row-major.
std::vector<int> cell_counts(const std::vector<cv::Point2f>& tracks, cv::Size image, const UncoveredRegionOptions& options);

// Disjoint rectangles (unions of whole cells, clipped to the image) that together
// cover every cell holding fewer than min_tracks_per_cell tracks, in row-major order
// of their top-left cell.
std::vector<cv::Rect> uncovered_regions(const std::vector<cv::Point2f>& tracks, cv::Size image,
                                        const UncoveredRegionOptions& options);

// The same against the last keyframe: `keyframe_counts` are its cell_counts right
// after its new tracks were added, `shift` the image motion since (pixels, the median
// displacement of the tracks it shares with now).
std::vector<cv::Rect> uncovered_regions(const std::vector<cv::Point2f>& tracks, cv::Size image,
                                        const std::vector<int>& keyframe_counts, cv::Point2f shift,
                                        const UncoveredRegionOptions& options);

// Total area of the rectangles over the image's (they are disjoint).
double area_fraction(const std::vector<cv::Rect>& regions, cv::Size image);

}  // namespace skinmap
