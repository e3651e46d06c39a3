// Realignment targets through the real server: stored with their images, read back
// byte for byte, refused when malformed, invisible to another clinic.
#include <gtest/gtest.h>

#include <boost/beast/core/detail/base64.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/server/platform_fixture.h"

namespace skinmap::testing {
namespace {

std::string png_of(int value) {
  cv::Mat image(24, 32, CV_8UC1, cv::Scalar(value));
  std::vector<unsigned char> png;
  cv::imencode(".png", image, png);
  return std::string(png.begin(), png.end());
}

std::string base64(const std::string& bytes) {
  std::string out(boost::beast::detail::base64::encoded_size(bytes.size()), '\0');
  out.resize(boost::beast::detail::base64::encode(out.data(), bytes.data(), bytes.size()));
  return out;
}

TEST(ServerRealignment, ATargetIsStoredWithItsImagesAndOnlyItsClinicSeesIt) {
  Platform p;
  const std::int64_t visit = p.new_visit(p.token_a, "R-1");
  const std::string url = "/api/v1/visits/" + std::to_string(visit) + "/realignment-targets";
  const std::string camera = png_of(40), ultrasound = png_of(200);
  nlohmann::json body = {{"name", "lesion 1"},
                         {"T_world_image", {1, 0, 0, 5.5, 0, 1, 0, -2, 0, 0, 1, 30, 0, 0, 0, 1}},
                         {"camera_frame_png", base64(camera)},
                         {"ultrasound_png", base64(ultrasound)}};
  const HttpReply created = p.http().request("POST", url, body.dump(), bearer(p.token_a));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int64_t id = created.json()["id"];
  EXPECT_EQ(created.json()["T_world_image"][3], 5.5);

  const HttpReply listed = p.http().request("GET", url, "", bearer(p.token_a));
  ASSERT_EQ(listed.json()["realignment_targets"].size(), 1u);
  const std::string target = "/api/v1/realignment-targets/" + std::to_string(id);
  EXPECT_EQ(p.http().request("GET", target + "/camera-frame", "", bearer(p.token_a)).body, camera);
  EXPECT_EQ(p.http().request("GET", target + "/ultrasound", "", bearer(p.token_a)).body, ultrasound);

  EXPECT_EQ(p.http().request("GET", url, "", bearer(p.token_b)).status, 404);
  EXPECT_EQ(p.http().request("POST", url, body.dump(), bearer(p.token_b)).status, 404);
  EXPECT_EQ(p.http().request("GET", target + "/camera-frame", "", bearer(p.token_b)).status, 404);
  EXPECT_EQ(p.http().request("GET", target + "/ultrasound", "", bearer(p.token_b)).status, 404);

  nlohmann::json not_png = body;
  not_png["camera_frame_png"] = base64("not an image at all");
  const HttpReply bad_image = p.http().request("POST", url, not_png.dump(), bearer(p.token_a));
  EXPECT_EQ(bad_image.status, 400);
  EXPECT_NE(bad_image.body.find("camera_frame_png"), std::string::npos) << bad_image.body;
  nlohmann::json sheared = body;
  sheared["T_world_image"][1] = 0.5;
  const HttpReply bad_pose = p.http().request("POST", url, sheared.dump(), bearer(p.token_a));
  EXPECT_EQ(bad_pose.status, 400);
  EXPECT_NE(bad_pose.body.find("T_world_image"), std::string::npos) << bad_pose.body;
  EXPECT_EQ(p.http().request("GET", url, "", bearer(p.token_a)).json()["realignment_targets"].size(), 1u);
}

}  // namespace
}  // namespace skinmap::testing
