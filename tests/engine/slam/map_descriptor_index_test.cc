#include "engine/slam/map_descriptor_index.h"

#include <algorithm>
#include <random>

#include "engine/core/error.h"

#include <gtest/gtest.h>

namespace skinmap {
namespace {

// Map points with two noisy views of a random SIFT-like descriptor each (integers
// 0..255, as OpenCV's SIFT gives), and queries that are third noisy views of half of them.
struct DescriptorWorld {
  SkinMap map;
  FrameFeatures query;
  std::vector<int> truth;  // point of each query row
};

DescriptorWorld make_world(int points, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> value(0, 80);
  std::normal_distribution<double> jitter(0.0, noise);
  DescriptorWorld w;
  std::vector<cv::Mat> base;
  for (int p = 0; p < points; ++p) {
    cv::Mat d(1, 128, CV_32F);
    for (int j = 0; j < 128; ++j) d.at<float>(j) = static_cast<float>(value(rng));
    base.push_back(d);
  }
  auto noisy = [&](const cv::Mat& d) {
    cv::Mat out(1, 128, CV_32F);
    for (int j = 0; j < 128; ++j) {
      out.at<float>(j) = static_cast<float>(std::clamp(std::round(d.at<float>(j) + jitter(rng)), 0.0, 255.0));
    }
    return out;
  };
  for (int k = 0; k < 2; ++k) {
    Keyframe frame;
    for (int p = 0; p < points; ++p) {
      frame.features.keypoints.emplace_back(0.f, 0.f, 1.f);
      frame.features.undistorted.emplace_back(0.0, 0.0);
      frame.features.descriptors.push_back(noisy(base[static_cast<std::size_t>(p)]));
    }
    w.map.add_keyframe(std::move(frame));
  }
  for (int p = 0; p < points; ++p) {
    const int index = w.map.add_point(Eigen::Vector3d::Zero());
    w.map.add_observation(index, 0, p);
    w.map.add_observation(index, 1, p);
  }
  for (int p = 0; p < points; p += 2) {
    w.query.keypoints.emplace_back(0.f, 0.f, 1.f);
    w.query.undistorted.emplace_back(0.0, 0.0);
    w.query.descriptors.push_back(noisy(base[static_cast<std::size_t>(p)]));
    w.truth.push_back(p);
  }
  return w;
}

double precision(const std::vector<PointMatch>& matches, const std::vector<int>& truth) {
  int correct = 0;
  for (const PointMatch& m : matches) correct += truth[static_cast<std::size_t>(m.keypoint)] == m.point ? 1 : 0;
  return matches.empty() ? 0.0 : static_cast<double>(correct) / static_cast<double>(matches.size());
}

TEST(MapDescriptorIndex, RetrievesTheRightPointsWithBothCriteria) {
  const DescriptorWorld w = make_world(2000, 6.0, 1);
  for (const RetrievalCriterion criterion : {RetrievalCriterion::kDistinctPointRatio, RetrievalCriterion::kThesis}) {
    RetrievalOptions options;
    options.criterion = criterion;
    const MapDescriptorIndex index(w.map, options);
    EXPECT_EQ(index.descriptor_count(), 4000u);
    const std::vector<PointMatch> matches = index.retrieve(w.query);
    EXPECT_GT(matches.size(), 0.8 * w.truth.size()) << static_cast<int>(criterion);
    EXPECT_GT(precision(matches, w.truth), 0.98) << static_cast<int>(criterion);
  }
}

// A map of one keyframe whose every point has one of `descriptors` (1 x 128 each).
SkinMap map_of(const std::vector<cv::Mat>& descriptors) {
  SkinMap map;
  Keyframe frame;
  for (const cv::Mat& d : descriptors) {
    frame.features.keypoints.emplace_back(0.f, 0.f, 1.f);
    frame.features.undistorted.emplace_back(0.0, 0.0);
    frame.features.descriptors.push_back(d);
  }
  map.add_keyframe(std::move(frame));
  for (std::size_t p = 0; p < descriptors.size(); ++p) {
    map.add_observation(map.add_point(Eigen::Vector3d::Zero()), 0, static_cast<int>(p));
  }
  return map;
}

// Two large bins and many small ones, as SIFT histograms are. Candidate A has the
// query's large bins exactly but none of its small ones; B shares every small bin and
// moves 50 between the large ones. Euclidean distance (56 against 71) prefers A; the
// Hellinger distance of RootSIFT, which weighs how the whole histogram is spread,
// prefers B (Bhattacharyya coefficient 0.996 against 0.62).
TEST(MapDescriptorIndex, RootSiftRanksByTheHellingerDistance) {
  auto descriptor = [](float big0, float big1, float small) {
    cv::Mat d(1, 128, CV_32F, cv::Scalar(small));
    d.at<float>(0) = big0;
    d.at<float>(1) = big1;
    return d;
  };
  const SkinMap map = map_of({descriptor(200, 200, 0), descriptor(150, 250, 5)});
  FrameFeatures query;
  query.keypoints.emplace_back(0.f, 0.f, 1.f);
  query.undistorted.emplace_back(0.0, 0.0);
  query.descriptors = descriptor(200, 200, 5);
  RetrievalOptions options;
  options.max_distance = 1e6f;
  for (const bool root : {true, false}) {
    options.root_sift = root;
    const std::vector<PointMatch> found = MapDescriptorIndex(map, options).retrieve(query);
    ASSERT_EQ(found.size(), 1u) << root;
    EXPECT_EQ(found[0].point, root ? 1 : 0) << root;
  }
}

// The trees are randomised but seeded: with a search too short to be exact, what is
// found depends on the trees, and two indices over the same map must still agree
// (Debian's libflann 1.9 drew its trees from std::random_device, so reruns differed).
TEST(MapDescriptorIndex, TwoIndicesOverTheSameMapRetrieveTheSame) {
  const DescriptorWorld w = make_world(3000, 14.0, 5);
  RetrievalOptions options;
  options.checks = 8;
  const std::vector<PointMatch> a = MapDescriptorIndex(w.map, options).retrieve(w.query);
  const std::vector<PointMatch> b = MapDescriptorIndex(w.map, options).retrieve(w.query);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].keypoint, b[i].keypoint);
    EXPECT_EQ(a[i].point, b[i].point);
    EXPECT_EQ(a[i].distance, b[i].distance);
  }
  // Short enough that the trees matter: an exact search finds more.
  options.checks = 1024;
  EXPECT_GT(MapDescriptorIndex(w.map, options).retrieve(w.query).size(), a.size() + 10);
}

TEST(MapDescriptorIndex, IndexesOnlyTheChosenPoints) {
  const DescriptorWorld w = make_world(400, 6.0, 2);
  const MapDescriptorIndex index(w.map, RetrievalOptions{}, [](int p) { return p % 4 == 0; });
  EXPECT_EQ(index.descriptor_count(), 200u);
  for (const PointMatch& m : index.retrieve(w.query)) EXPECT_EQ(m.point % 4, 0);
}

TEST(MapDescriptorIndex, AGrowingIndexFindsWhatAFreshIndexOverTheSameSetFinds) {
  const DescriptorWorld w = make_world(2000, 6.0, 3);
  // The set grows in steps (skin getting old) and loses some points again (seen anew).
  MapDescriptorIndex growing{RetrievalOptions{}};
  std::vector<char> wanted(2000, 0);
  for (int step = 1; step <= 4; ++step) {
    for (int p = 0; p < 500 * step; ++p) wanted[static_cast<std::size_t>(p)] = 1;
    for (int p = 0; p < 500 * step; p += 7) wanted[static_cast<std::size_t>(p)] = step % 2 == 0 ? 0 : 1;
    growing.update(w.map, wanted);
  }
  const MapDescriptorIndex fresh(w.map, RetrievalOptions{}, [&](int p) { return wanted[static_cast<std::size_t>(p)] != 0; });
  EXPECT_EQ(growing.descriptor_count(), fresh.descriptor_count());
  const std::vector<PointMatch> a = growing.retrieve(w.query), b = fresh.retrieve(w.query);
  for (const PointMatch& m : a) EXPECT_TRUE(wanted[static_cast<std::size_t>(m.point)]) << m.point;
  std::size_t same = 0;
  for (const PointMatch& m : a) {
    same += std::count_if(b.begin(), b.end(), [&](const PointMatch& n) { return n.keypoint == m.keypoint && n.point == m.point; });
  }
  EXPECT_GT(b.size(), 800u);
  EXPECT_EQ(same, b.size());
  EXPECT_EQ(a.size(), b.size());
  EXPECT_GT(precision(a, w.truth), 0.98);
}

TEST(MapDescriptorIndex, RejectsBadOptions) {
  RetrievalOptions options;
  options.neighbours = 2;
  EXPECT_NE(options.check().find("neighbours"), std::string::npos);
  SkinMap empty;
  EXPECT_THROW(MapDescriptorIndex(empty, options), Error);
}

}  // namespace
}  // namespace skinmap
