#include "engine/io/image_header.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

TEST(ImageHeader, ReadsPngAndJpegSizesWithoutDecoding) {
  testing::TempDir dir;
  cv::imwrite((dir / "g.png").string(), cv::Mat(7, 13, CV_8UC1, cv::Scalar(3)));
  cv::imwrite((dir / "c.png").string(), cv::Mat(5, 11, CV_8UC3, cv::Scalar::all(3)));
  cv::imwrite((dir / "w.png").string(), cv::Mat(5, 11, CV_16UC1, cv::Scalar(3)));
  cv::imwrite((dir / "c.jpg").string(), cv::Mat(33, 17, CV_8UC3, cv::Scalar::all(90)));
  cv::imwrite((dir / "g.jpg").string(), cv::Mat(9, 8, CV_8UC1, cv::Scalar(90)));
  std::string why;
  auto g = read_image_header(dir / "g.png", &why);
  ASSERT_TRUE(g) << why;
  EXPECT_EQ(g->width, 13);
  EXPECT_EQ(g->height, 7);
  EXPECT_EQ(g->channels, 1);
  EXPECT_EQ(read_image_header(dir / "c.png", &why)->channels, 3);
  EXPECT_EQ(read_image_header(dir / "w.png", &why)->bit_depth, 16);
  auto c = read_image_header(dir / "c.jpg", &why);
  ASSERT_TRUE(c) << why;
  EXPECT_EQ(c->format, ImageHeader::Format::kJpeg);
  EXPECT_EQ(c->width, 17);
  EXPECT_EQ(c->height, 33);
  EXPECT_EQ(c->channels, 3);
  EXPECT_EQ(read_image_header(dir / "g.jpg", &why)->channels, 1);
}

TEST(ImageHeader, ExplainsWhatIsWrong) {
  testing::TempDir dir;
  testing::write_text_file(dir / "empty.png", "");
  testing::write_text_file(dir / "text.png", "hello");
  testing::write_text_file(dir / "short.png", std::string("\x89PNG\r\n\x1a\n\0\0", 10));
  std::string why;
  EXPECT_FALSE(read_image_header(dir / "empty.png", &why));
  EXPECT_EQ(why, "the file is empty");
  EXPECT_FALSE(read_image_header(dir / "text.png", &why));
  EXPECT_EQ(why, "the file is neither a PNG nor a JPEG image");
  EXPECT_FALSE(read_image_header(dir / "short.png", &why));
  EXPECT_EQ(why, "the PNG header is truncated");
  EXPECT_FALSE(read_image_header(dir / "absent.png", &why));
  EXPECT_EQ(why, "cannot open the file");
}

}  // namespace
}  // namespace skinmap
