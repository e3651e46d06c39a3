// Bad PLUS input fails with an Error naming what and where.
#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "engine/io/metaimage.h"
#include "engine/volume/plus_config.h"
#include "engine/volume/plus_sequence.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kGood = R"(<PlusConfiguration version="2.1">
  <CoordinateDefinitions>
    <Transform From="Image" To="Probe" Matrix="0.1 0 0 1  0 0.1 0 2  0 0 0.1 3  0 0 0 1"/>
  </CoordinateDefinitions>
  <!-- comment -->
  <VolumeReconstruction OutputSpacing="0.5 0.5 0.5" ClipRectangleOrigin="1 2" ClipRectangleSize="30 40"
    Interpolation="LINEAR" CompoundingMode="MAXIMUM" FillHoles="ON">
    <HoleFilling><HoleFillingElement Type="STICK" StickLengthLimit="7" NumberOfSticksToUse="2"/></HoleFilling>
  </VolumeReconstruction>
</PlusConfiguration>)";

TEST(PlusConfig, ReadsSettings) {
  const PlusReconstructionConfig c = parse_plus_config(kGood, "good.xml");
  EXPECT_DOUBLE_EQ(c.image_to_probe(0, 3), 1.0);
  EXPECT_DOUBLE_EQ(c.options.spacing_mm, 0.5);
  EXPECT_EQ(c.options.interpolation, Interpolation::kLinear);
  EXPECT_EQ(c.options.compounding, Compounding::kMaximum);
  EXPECT_EQ(c.options.clip.width, 30);
  EXPECT_EQ(c.options.fill.method, HoleFillMethod::kStick);
  EXPECT_EQ(c.options.fill.stick_length, 7);
  EXPECT_EQ(c.options.fill.sticks_to_use, 2);
}

TEST(PlusConfig, MalformedXmlNamesLine) {
  const std::string unclosed = std::string(kGood).substr(0, std::string(kGood).size() - 22);
  const std::string e = error_of([&] { parse_plus_config(unclosed, "bad.xml"); });
  EXPECT_NE(e.find("bad.xml:"), std::string::npos) << e;
  EXPECT_NE(e.find("closing tag"), std::string::npos) << e;
  EXPECT_NE(error_of([&] { parse_plus_config("<A><B>", "y.xml"); }).find("not closed"), std::string::npos);
  const std::string e2 = error_of([&] { parse_plus_config("<A><B></A>", "x.xml"); });
  EXPECT_NE(e2.find("</A> closes <B>"), std::string::npos) << e2;
}

TEST(PlusConfig, BadSettingNamesAttribute) {
  std::string s = kGood;
  s.replace(s.find("LINEAR"), 6, "CUBIC");
  const std::string e = error_of([&] { parse_plus_config(s, "c.xml"); });
  EXPECT_NE(e.find("Interpolation"), std::string::npos) << e;
  std::string no_calib = kGood;
  no_calib.replace(no_calib.find("To=\"Probe\""), 10, "To=\"Other\"");
  EXPECT_NE(error_of([&] { parse_plus_config(no_calib, "c.xml"); }).find("Image"), std::string::npos);
  std::string bad_matrix = kGood;
  bad_matrix.replace(bad_matrix.find("0 0 0 1\""), 8, "0 0 1\"");
  EXPECT_NE(error_of([&] { parse_plus_config(bad_matrix, "c.xml"); }).find("Matrix"), std::string::npos);
}

void write_sequence(const std::filesystem::path& path, int frames,
                    const std::vector<std::pair<std::string, std::string>>& fields) {
  MetaImageHeader h;
  h.ndims = 3;
  h.dim_size = {4, 3, frames};
  h.spacing = {1, 1, 1};
  h.offset = {0, 0, 0};
  h.extra_fields = fields;
  std::vector<std::uint8_t> data(static_cast<std::size_t>(12 * frames), 7);
  write_metaimage(path, h, data.data(), data.size(), false);
}

TEST(PlusSequence, WithoutTransformsNamesField) {
  testing::TempDir dir;
  write_sequence(dir / "s.igs.mha", 2, {{"Seq_Frame0000_ImageStatus", "OK"}, {"Seq_Frame0001_ImageStatus", "OK"}});
  PlusSequence s(dir / "s.igs.mha");
  const std::string e = error_of([&] { s.image_to_reference(Eigen::Matrix4d::Identity()); });
  EXPECT_NE(e.find("Seq_Frame0000_ProbeToTrackerTransform"), std::string::npos) << e;
}

TEST(PlusSequence, MismatchedFrameCountFails) {
  testing::TempDir dir;
  const std::string t = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1";
  write_sequence(dir / "s.igs.mha", 3, {{"Seq_Frame0000_ProbeToTrackerTransform", t},
                                        {"Seq_Frame0005_ProbeToTrackerTransform", t}});
  const std::string e = error_of([&] { PlusSequence s(dir / "s.igs.mha"); });
  EXPECT_NE(e.find("Seq_Frame0005"), std::string::npos) << e;
  EXPECT_NE(e.find("3 frames"), std::string::npos) << e;
  write_sequence(dir / "t.igs.mha", 3, {{"Seq_Frame0000_ProbeToTrackerTransform", t}});
  EXPECT_NE(error_of([&] { PlusSequence s(dir / "t.igs.mha"); }).find("DimSize"), std::string::npos);
}

TEST(PlusSequence, InvalidTransformSkipsFrame) {
  testing::TempDir dir;
  const std::string t = "1 0 0 5 0 1 0 0 0 0 1 0 0 0 0 1";
  write_sequence(dir / "s.igs.mha", 2,
                 {{"Seq_Frame0000_ProbeToTrackerTransform", t}, {"Seq_Frame0000_ReferenceToTrackerTransform", t},
                  {"Seq_Frame0001_ProbeToTrackerTransform", t}, {"Seq_Frame0001_ProbeToTrackerTransformStatus", "INVALID"},
                  {"Seq_Frame0001_ReferenceToTrackerTransform", t}});
  PlusSequence s(dir / "s.igs.mha");
  const auto poses = s.image_to_reference(Eigen::Matrix4d::Identity());
  ASSERT_TRUE(poses[0].has_value());
  EXPECT_TRUE(poses[0]->isIdentity(1e-12));
  EXPECT_FALSE(poses[1].has_value());
  std::string bad = "1 0 0";
  write_sequence(dir / "b.igs.mha", 1, {{"Seq_Frame0000_ProbeToTrackerTransform", bad},
                                        {"Seq_Frame0000_ReferenceToTrackerTransform", t}});
  PlusSequence b(dir / "b.igs.mha");
  EXPECT_NE(error_of([&] { b.image_to_reference(Eigen::Matrix4d::Identity()); }).find("16 numbers"), std::string::npos);
}

}  // namespace
}  // namespace skinmap
